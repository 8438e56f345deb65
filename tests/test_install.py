"""Install metadata: torch optional and pinned, SPDX license; inference works without torch (issue 9)."""

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _pyproject():
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_torch_is_an_optional_pinned_extra():
    proj = _pyproject()["project"]
    core = [d for d in proj["dependencies"] if d.lower().startswith("torch")]
    assert core == []
    assert proj["optional-dependencies"]["nn"] == ["torch==2.13.0"]


def test_license_is_an_spdx_string():
    assert _pyproject()["project"]["license"] == "BSD-3-Clause"


def test_makefile_installs_torch_through_torch_index():
    mk = (ROOT / "Makefile").read_text()
    assert "TORCH_INDEX ?=" in mk and "$(if $(TORCH_INDEX),--index-url $(TORCH_INDEX))" in mk


NO_TORCH = """
import sys
sys.modules["torch"] = None  # any `import torch` now raises ImportError, as on a machine without it
import numpy as np
from helpers import random_predictor
from symctl.nn import NARXPredictor, train_mlp
from symctl import errors
p = random_predictor().save(sys.argv[1])
pred = NARXPredictor.load(p)
chi = np.ones((3, 8))
f = pred.casadi_step()
assert np.allclose(np.array(f(chi[0])).ravel(), pred.predict(chi)[0])
try:
    train_mlp(np.zeros((5, 2)), np.zeros((5, 1)), np.zeros((5, 2)), np.zeros((5, 1)), hidden=2)
except errors.OptionalDependencyError as exc:
    print("refused:", "symctl[nn]" in str(exc))
"""


def test_inference_runs_without_torch_and_training_says_how_to_install_it(tmp_path):
    out = subprocess.run([sys.executable, "-c", NO_TORCH, str(tmp_path / "w.npz")], capture_output=True, text=True,
                         cwd=ROOT / "tests", timeout=300)
    assert out.stdout.strip() == "refused: True", out.stderr[-2000:]
