"""The examples of docs/python.md run as written: every ```python block with `>>>` lines is a doctest, the blocks
of the page in order and sharing their names (a page reads top to bottom). A changed number, name or message in
the package fails here until the page says it too."""
import doctest
import os
import re

from conftest import SOURCE_DIR

PAGES = [SOURCE_DIR / "docs" / "python.md"]


def python_blocks(text):
    """(line of the block's first code line, code) of each ```python block."""
    for m in re.finditer(r"```python\n(.*?)```", text, flags=re.S):
        yield text[: m.start()].count("\n") + 2, m.group(1)


def run_page(path, workdir):
    parser = doctest.DocTestParser()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    names = {}
    cwd = os.getcwd()
    os.chdir(workdir)  # files the examples write (cal.json) go here; examples/ is linked in for the ones they read
    try:
        for line, code in python_blocks(path.read_text()):
            if ">>>" not in code:
                continue
            test = parser.get_doctest(code, names, path.name, str(path), line - 1)
            runner.run(test, clear_globs=False)
            names = test.globs
    finally:
        os.chdir(cwd)
    return runner.summarize(verbose=False)


def test_python_page_examples(tmp_path, monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    os.symlink(SOURCE_DIR / "examples", tmp_path / "examples")
    for page in PAGES:
        result = run_page(page, tmp_path)
        assert result.attempted > 30, f"{page}: only {result.attempted} examples found"
        assert result.failed == 0, f"{page}: {result.failed} of {result.attempted} examples fail (printed above)"
