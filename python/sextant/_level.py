"""Loads the compiled core built for this CPU.

A build holds the core once per x86-64 instruction-set level (CMake's SEXTANT_LEVELS:
``_sextant_x86_64``, ``_sextant_x86_64_v3``, ``_sextant_x86_64_v4``, or one level), listed
in ``_levels.txt``. The level is chosen as the ``sextant`` launcher chooses it, by the same
C function (``_cpu_level.so``, through ctypes): the one the environment variable
``SEXTANT_LEVEL`` names, else the highest this CPU and its operating system run. The module
is then importable as ``sextant._sextant``.
"""
import ctypes
import importlib
import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))


def built_levels():
    """The levels this package holds, in the build's order."""
    with open(os.path.join(_HERE, "_levels.txt")) as f:
        return [s for s in f.read().strip().split(",") if s]


def choose(levels=None, forced=None):
    """The level to load: `forced` (default: $SEXTANT_LEVEL) or the highest this CPU runs.
    Raises ImportError with the launcher's reason when none can be loaded."""
    levels = built_levels() if levels is None else list(levels)
    forced = os.environ.get("SEXTANT_LEVEL", "") if forced is None else forced
    lib = ctypes.CDLL(os.path.join(_HERE, "_cpu_level.so"))
    lib.sextant_choose_level.argtypes = [ctypes.POINTER(ctypes.c_char_p), ctypes.c_int, ctypes.c_char_p,
                                         ctypes.c_char_p, ctypes.c_int]
    lib.sextant_choose_level.restype = ctypes.c_int
    names = (ctypes.c_char_p * len(levels))(*[s.encode() for s in levels])
    why = ctypes.create_string_buffer(512)
    i = lib.sextant_choose_level(names, len(levels), forced.encode(), why, len(why))
    if i < 0:
        raise ImportError("sextant: " + why.value.decode())
    return levels[i]


def load(package):
    """Imports the chosen level's module and registers it as `package`._sextant."""
    level = choose()
    module = importlib.import_module("." + "_sextant_" + level.replace("-", "_"), package)
    sys.modules[package + "._sextant"] = module
    return module
