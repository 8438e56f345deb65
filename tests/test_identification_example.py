"""docs/identification.md's example runs and identifies the base parameters (issue 11)."""

import re
from pathlib import Path

import numpy as np

DOC = Path(__file__).resolve().parents[1] / "docs" / "identification.md"


def test_the_identification_example_recovers_the_base_parameters(capsys):
    block = re.search(r"```python\n(.*?)```", DOC.read_text(), flags=re.S).group(1)
    ns = {}
    exec(compile(block.replace("6.0, Ts", "1.5, Ts"), str(DOC), "exec"), ns)  # 1.5 s of data instead of 6
    err = np.abs(ns["pib_hat"] - ns["pib_true"])
    assert (len(ns["pib_hat"]), float(err.max()) < 0.02 * float(np.abs(ns["pib_true"]).max()),
            "base parameter" in capsys.readouterr().out) == (6, True, True)
