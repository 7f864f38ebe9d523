"""servotween.interp as a package: its public names, and that it runs on numpy alone."""

from __future__ import annotations

import subprocess
import sys

import servotween.interp as interp


def test_public_names_exist_once():
    assert len(interp.__all__) == len(set(interp.__all__))
    missing = [name for name in interp.__all__ if not hasattr(interp, name)]
    assert not missing
    assert set(interp.ROTATION_METHODS) == {"slerp", "squad"}
    assert set(interp.POLYNOMIAL_SOLVERS) == {"barycentric", "vandermonde"}


def test_imports_numpy_and_nothing_else_of_ours():
    code = "import sys, servotween.interp\nprint(' '.join(sys.modules))"
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    ours = {m for m in loaded if m.startswith("servotween.")}
    assert ours and all(m.startswith("servotween.interp") for m in ours)
    # top-level packages besides the standard library (and interpreter hooks such as the editable finder)
    third = {m.split(".")[0] for m in loaded} - set(sys.stdlib_module_names) - {"servotween", "__main__"}
    assert {m for m in third if not m.startswith("_")} == {"numpy"}
