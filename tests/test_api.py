"""The Python API: the README's example runs as written, and each function is documented."""
import re
from pathlib import Path

import numpy as np

import activerod

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs(capsys):
    text = README.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README.md has no python example"
    ns = {}
    exec(compile(blocks[0], "README.md", "exec"), ns)
    out = capsys.readouterr().out
    assert "sinusoid-bend" in out and "completed" in out
    errs = ns["study"]["layouts"]["end-corrected"]["errors"]["exit_speed"]
    # the end-corrected chain is second order: the error falls by more than 3 per doubling of N
    assert all(a > 3 * b for a, b in zip(errs, errs[1:])), errs
    assert np.allclose(ns["s0"][0], 0.0) and ns["s0"][2] > ns["s0"][1] > 0


def test_api_functions_have_numpydoc_docstrings():
    for name in activerod.__all__:
        doc = getattr(activerod, name).__doc__ or ""
        assert "Returns" in doc or "Raises" in doc, name


def test_no_top_level_continuum_multibody_comparisons_in_site_packages():
    import importlib.util
    for name in ("continuum", "multibody", "comparisons"):
        spec = importlib.util.find_spec(name)
        # an editable or source-tree run may find the folder itself; an install must not add one
        assert spec is None or Path(spec.origin).resolve().parent.parent == README.parent, (name, spec)
