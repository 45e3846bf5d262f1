"""The build step of `pip install .` (pyproject.toml): CMake builds the pybind11 module
and the command-line program, which go into the package (sextant/_sextant*.so,
sextant/bin/sextant). The CMake build folder is $SEXTANT_CMAKE_BUILD_DIR, else the
README's set-up build (build/) when it is configured, else build/pip (configured here,
Release, without the tests). A configured folder is built as it is configured: a no-op
when it is up to date."""
import glob
import os
import re
import shutil
import subprocess

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.dist import Distribution

ROOT = os.path.dirname(os.path.abspath(__file__))


def version():
    """The one version of sextant: CMakeLists.txt's project(sextant VERSION x.y.z), which the
    program (`sextant --version`) and the module (sextant.__version__) are built with."""
    with open(os.path.join(ROOT, "CMakeLists.txt")) as f:
        m = re.search(r"project\(sextant VERSION ([0-9.]+)", f.read())
    if not m:
        raise RuntimeError("CMakeLists.txt: no project(sextant VERSION ...) line")
    return m.group(1)


class CMakeBuildPy(build_py):
    def run(self):
        super().run()
        build = os.environ.get("SEXTANT_CMAKE_BUILD_DIR")
        if not build:
            setup_build = os.path.join(ROOT, "build")
            configured = os.path.exists(os.path.join(setup_build, "CMakeCache.txt"))
            build = setup_build if configured else os.path.join(ROOT, "build", "pip")
        if not os.path.exists(os.path.join(build, "CMakeCache.txt")):
            subprocess.check_call(["cmake", "-S", ROOT, "-B", build, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
                                   "-DSEXTANT_BUILD_TESTS=OFF"])
        jobs = os.environ.get("SEXTANT_BUILD_JOBS", "2")
        subprocess.check_call(["cmake", "--build", build, "-j", jobs, "--target", "_sextant", "sextant"])
        pkg = os.path.join(self.build_lib, "sextant")
        modules = glob.glob(os.path.join(build, "python", "sextant", "_sextant*.so"))
        if len(modules) != 1:
            raise RuntimeError(f"expected one built module in {build}/python/sextant, found {modules}")
        shutil.copy2(modules[0], pkg)
        os.makedirs(os.path.join(pkg, "bin"), exist_ok=True)
        shutil.copy2(os.path.join(build, "sextant"), os.path.join(pkg, "bin", "sextant"))


class BinaryDistribution(Distribution):
    def has_ext_modules(self):
        return True  # a platform wheel: the package holds a compiled module and program


setup(version=version(), cmdclass={"build_py": CMakeBuildPy}, distclass=BinaryDistribution)
