"""The README's examples run as printed and use only the package's public API
(``tpgmm_wbc.__all__``), which resolves name by name."""

import ast
import re
from pathlib import Path

import pytest

import tpgmm_wbc

README = Path(__file__).resolve().parents[1] / "README.md"


def _examples() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_every_public_name_resolves_and_nothing_else_is_claimed():
    assert tpgmm_wbc.__all__ == ["__version__", *sorted(n for n in tpgmm_wbc.__all__ if n != "__version__")]
    for name in tpgmm_wbc.__all__:
        assert getattr(tpgmm_wbc, name) is not None, name
        if name != "__version__":
            assert getattr(tpgmm_wbc, name).__name__ == name
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        tpgmm_wbc.nothing_here  # noqa: B018


def test_the_readme_has_examples_that_import_only_public_names():
    examples = _examples()
    assert len(examples) >= 2
    for code in examples:
        for node in ast.walk(ast.parse(code)):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("tpgmm_wbc"):
                assert node.module == "tpgmm_wbc", f"README imports from {node.module}: use the public API"
                assert {a.name for a in node.names} <= set(tpgmm_wbc.__all__)
            if isinstance(node, ast.Import):
                assert all(not a.name.startswith("tpgmm_wbc.") for a in node.names)


@pytest.mark.parametrize("index", range(len(_examples())))
def test_the_readme_examples_run(index, capsys):
    exec(compile(_examples()[index], f"README example {index}", "exec"), {})
    assert capsys.readouterr().out  # each example prints what it shows
