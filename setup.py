"""The build step of `pip install .` (pyproject.toml): CMake builds the pybind11 modules
and the command-line programs, which go into the package (sextant/_sextant_LEVEL*.so,
sextant/bin/sextant and sextant/bin/sextant-LEVEL). The CMake build folder is
$SEXTANT_CMAKE_BUILD_DIR (built as it is configured), else build/pip, configured here
(Release, without the tests) for the levels $SEXTANT_LEVELS names, by default CMake's
portable list: the core once per x86-64 level, the highest the CPU runs chosen at start
(src/sextant/dispatch/isa_level.hpp). A configured folder is built as it is configured:
a no-op when it is up to date."""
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
        build = os.environ.get("SEXTANT_CMAKE_BUILD_DIR") or os.path.join(ROOT, "build", "pip")
        if not os.path.exists(os.path.join(build, "CMakeCache.txt")):
            configure = ["cmake", "-S", ROOT, "-B", build, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
                         "-DSEXTANT_BUILD_TESTS=OFF"]
            if os.environ.get("SEXTANT_LEVELS"):
                configure.append("-DSEXTANT_LEVELS=" + os.environ["SEXTANT_LEVELS"])
            subprocess.check_call(configure)
        jobs = os.environ.get("SEXTANT_BUILD_JOBS", "2")
        subprocess.check_call(["cmake", "--build", build, "-j", jobs, "--target", "sextant_package"])
        pkg = os.path.join(self.build_lib, "sextant")
        built = os.path.join(build, "python", "sextant")
        with open(os.path.join(built, "_levels.txt")) as f:
            levels = [s for s in f.read().strip().split(",") if s]
        os.makedirs(os.path.join(pkg, "bin"), exist_ok=True)
        for name in ["_levels.txt", "_cpu_level.so"]:
            shutil.copy2(os.path.join(built, name), pkg)
        shutil.copy2(os.path.join(build, "sextant"), os.path.join(pkg, "bin", "sextant"))
        for level in levels:
            module = glob.glob(os.path.join(built, "_sextant_" + level.replace("-", "_") + ".*so"))
            if len(module) != 1:
                raise RuntimeError(f"expected one module for level {level} in {built}, found {module}")
            shutil.copy2(module[0], pkg)
            shutil.copy2(os.path.join(build, "sextant-" + level), os.path.join(pkg, "bin", "sextant-" + level))


class BinaryDistribution(Distribution):
    def has_ext_modules(self):
        return True  # a platform wheel: the package holds a compiled module and program


setup(version=version(), cmdclass={"build_py": CMakeBuildPy}, distclass=BinaryDistribution)
