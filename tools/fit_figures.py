"""Write the figures of docs/fixtures.md's fitting section (docs/figures/fit/*.png).

Synthetic data with a known truth (σ = 0.1 mm noise, uneven density, a hole, 2 % outliers of
1–5 mm): a saddle-shaped scan and a helix-like taught seam, each fitted with ``vfix fit``.

Run:  python tools/fit_figures.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))


def main() -> None:
    import test_fit as T  # noqa: N812 - the setups of the tests
    from vfix.cli.main import main as vfix

    out = ROOT / "docs" / "figures" / "fit"
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(3)
    a, b = T._params(rng, 6000)
    scan, _ = T._corrupt(rng, T._saddle(a, b))
    rng = np.random.default_rng(1)
    t = np.sort(2.5 * 2 * np.pi * rng.random(2200) ** 1.3)
    t = t[(t < T.HOLE[0]) | (t > T.HOLE[1])][:2000]
    seam, _ = T._corrupt(rng, T._helix(t))
    with tempfile.TemporaryDirectory() as tmp:
        np.savetxt(Path(tmp) / "scan.csv", 1e3 * scan, delimiter=",", header="x,y,z [mm]")
        np.savetxt(Path(tmp) / "seam.csv", 1e3 * seam, delimiter=",", header="x,y,z [mm]")
        for name, kind in (("scan", "surface"), ("seam", "curve")):
            args = ["fit", str(Path(tmp) / f"{name}.csv"), "--kind", kind, "--scale", "1e-3"]
            args += ["--out", str(Path(tmp) / f"{name}.toml"), "--plot", str(out / f"{name}.png")]
            vfix(args)


if __name__ == "__main__":
    main()
