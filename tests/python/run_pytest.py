"""CTest entry point of the Python tests: `python3 run_pytest.py DIR [pytest args]`.

Exits 77 (CTest SKIP_RETURN_CODE) when pytest or numpy is missing for this interpreter, so that the suite skips
cleanly without them; pytest's "no tests collected" (5) is a failure, not a skip.
"""
import sys

try:
    import numpy  # noqa: F401
    import pytest
except ImportError as e:
    print(f"python tests skipped: {e} (Debian: python3-pytest python3-numpy)")
    sys.exit(77)

if __name__ == "__main__":
    rc = pytest.main(["-q", "-p", "no:cacheprovider", *sys.argv[1:]])
    sys.exit(1 if rc == 5 else int(rc))
