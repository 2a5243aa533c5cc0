"""The paper's Fig. 1 case from Python: beta = Gs = 0.15 on the default tissue, then
Cmax(t) and the final potential with matplotlib.

    python python/examples/fig1.py                      # the whole case, t_end = 600
    python python/examples/fig1.py --t-end 50 --out /tmp/fig1 --config small.toml

Writes `cmax.png` and `v_end.png` (and every output of `cardiomech run`) into `--out`;
the initial condition is cached in `--init` (as `cardiomech run --init`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import cardiomech  # noqa: E402


def main(argv: Optional[list[str]] = None) -> cardiomech.RunResult:
    """Runs the case and draws the two figures; returns the result."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--t-end", type=float, default=None, help="length of the coupled run")
    parser.add_argument("--config", type=Path, default=None, help="TOML configuration")
    parser.add_argument("--out", type=Path, default=Path("out/python_fig1"))
    parser.add_argument("--init", type=Path, default=Path("out/init"))
    args = parser.parse_args(argv)
    config = cardiomech.Config.from_toml(args.config) if args.config else cardiomech.Config()
    result = cardiomech.run(config, beta=0.15, gs=0.15, t_end=args.t_end, out=args.out, init=args.init)
    summary = result.summary
    print(f"{summary['classification']}: {summary['cycles']} cycles, mean period {summary['mean_period']}")

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(result.cmax["t"], result.cmax["cmax"])
    ax.set(xlabel="t", ylabel="Cmax", title=f"Cmax(t), beta = Gs = 0.15: {summary['classification']}")
    fig.tight_layout()
    fig.savefig(args.out / "python_cmax.png", dpi=120)

    fig, ax = plt.subplots(figsize=(4.5, 4))
    image = ax.imshow(result.v, origin="lower", cmap="viridis")
    fig.colorbar(image, ax=ax, label="v")
    ax.set(xlabel="i (X)", ylabel="j (Y)", title=f"v at t = {result.t:g}")
    fig.tight_layout()
    fig.savefig(args.out / "python_v_end.png", dpi=120)
    return result


if __name__ == "__main__":
    main()
