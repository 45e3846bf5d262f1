"""pytest set-up of the Python tests: the `slow` marker (tests that track whole runs to
compare them bit for bit or against a second run, and the two-beam runs of a whole beam);
the sanitizer build leaves them out
(pytest -m "not slow": tests/CMakeLists.txt), the main build runs them all."""


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: tracks whole runs; left out of the sanitizer build")
