"""`python -m sextant ...` and the `sextant` console script of a pip install: the
command-line program installed inside the package (sextant/bin/sextant), with the
arguments as given."""
import os
import sys


def main():
    exe = os.path.join(os.path.dirname(os.path.abspath(__file__)), "bin", "sextant")
    if not os.access(exe, os.X_OK):
        sys.stderr.write(f"sextant: error: the command-line program is not installed at {exe} "
                         "(install the package with pip, or use build/sextant)\n")
        sys.exit(2)
    os.execv(exe, [exe] + sys.argv[1:])


if __name__ == "__main__":
    main()
