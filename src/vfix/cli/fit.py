"""``vfix fit``: fit a manifold to a data file, write its scenario table and a plot."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["add_parser", "plot_fit", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``fit`` subcommand."""
    p = sub.add_parser(
        "fit",
        help="fit a curve, surface or primitive to a point or mesh file (writes TOML + PNG)",
        description=(
            "Fit a smooth manifold to DATA (a .csv/.txt/.xyz/.npy/.npz point file or a "
            ".stl/.obj/.ply mesh, extra vfix[mesh]) and write a scenario [[manifold]] table "
            "(--out FILE.toml, paste it into a scenario or use it as is) and a plot of the fit "
            "and its residuals (FILE.png). Prints the fit report."
        ),
    )
    p.add_argument("data", type=Path, help="point file or mesh")
    p.add_argument("--out", type=Path, required=True, help="the manifold table (.toml)")
    p.add_argument("--kind", default="surface",
                   choices=("curve", "surface", "plane", "sphere", "cylinder"),
                   help="what to fit (default surface)")  # fmt: skip
    p.add_argument("--scale", type=float, default=1.0, help="unit of the file in m (mm: 1e-3)")
    p.add_argument("--smoothing", type=float, default=None,
                   help="curve: noise σ [m] (default: cross-validation); surface: relative "
                   "bending weight (default 1e-2)")  # fmt: skip
    p.add_argument("--closed", action="store_true", help="curve: a closed loop")
    p.add_argument("--samples", type=int, default=5000, help="mesh: points sampled (default 5000)")
    p.add_argument("--plot", type=Path, default=None, help="plot file (default FILE.png)")


def _fit(args: argparse.Namespace) -> tuple[np.ndarray, Any]:
    from vfix import geometry as g
    from vfix.scenarios.fit import MESH_SUFFIXES, _mesh_points, read_points

    if args.data.suffix.lower() in MESH_SUFFIXES:
        P = _mesh_points(args.data, None, args.scale, args.samples, 0)
    else:
        P = read_points(args.data, args.scale)
    kw: dict[str, Any] = {}
    if args.kind == "curve":
        m = g.fit_curve(P, smoothing=args.smoothing, closed=args.closed)
    elif args.kind == "surface":
        m = g.fit_surface(P, smoothing=args.smoothing)
    else:
        m = {"plane": g.fit_plane, "sphere": g.fit_sphere, "cylinder": g.fit_cylinder}[args.kind](
            P, **kw
        )
    return P, m


def plot_fit(points: np.ndarray, manifold: Any, path: str | Path, title: str = "") -> Path:
    """A PNG of the data with the fitted manifold (left, 3-D) and of its residuals (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rep = manifold.fit_report
    fig = plt.figure(figsize=(11, 4.6))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    step = max(1, len(points) // 3000)
    inl = rep.inliers
    P = 1e3 * points
    ax.scatter(*P[::step][inl[::step]].T, s=1, c="0.55", label="data")
    if np.any(~inl):
        ax.scatter(*P[~inl].T, s=6, c="tab:red", label=f"outliers ({rep.n_outliers})")
    if manifold.k == 1:
        th = np.linspace(*manifold.domain[0], 600)
        C = 1e3 * np.array([manifold.point_at(t) for t in th])
        ax.plot(*C.T, c="tab:blue", lw=1.6, label="fit")
    else:
        d = np.where(np.isfinite(manifold.domain), manifold.domain, 0.0)
        if not np.all(np.isfinite(manifold.domain)):  # an unbounded plane: the data's extent
            d = np.array([np.nanmin(rep.parameters, 0), np.nanmax(rep.parameters, 0)]).T
        if not np.all(np.isfinite(d)):
            d = np.where(np.isfinite(d), d, 0.0)
        a, b = np.meshgrid(np.linspace(*d[0], 25), np.linspace(*d[1], 25), indexing="ij")
        S = 1e3 * manifold.points(np.column_stack([a.ravel(), b.ravel()])).reshape(25, 25, 3)
        ax.plot_wireframe(S[..., 0], S[..., 1], S[..., 2], color="tab:blue", lw=0.5,
                          label="fit")  # fmt: skip
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title or rep.method, fontsize=10)
    ax2 = fig.add_subplot(1, 2, 2)
    r = 1e3 * rep.residuals
    if manifold.k == 1:
        ax2.scatter(rep.parameters[inl, 0], r[inl], s=2, c="0.3")
        ax2.set_xlabel("θ (foot point) [m]")
        ax2.set_ylabel("distance to the fit [mm]")
    else:
        lim = np.percentile(np.abs(r[inl]), 99.5) if np.any(inl) else 1.0
        ax2.hist(r[inl], bins=60, range=(-lim, lim), color="0.4")
        ax2.set_xlabel("signed residual along e_⊥ [mm]")
        ax2.set_ylabel("points")
    ax2.set_title(f"residuals: RMS {1e3 * rep.rms:.3f} mm, max {1e3 * rep.max:.3f} mm, "
                  f"σ {1e3 * rep.noise:.3f} mm", fontsize=10)  # fmt: skip
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``vfix fit``; returns the exit code."""
    from vfix.scenarios.fit import manifold_table, to_toml

    P, m = _fit(args)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    head = f"# vfix fit {args.data} --kind {args.kind}\n# {m.fit_report.summary()}\n"
    out.write_text(head + to_toml(manifold_table(m)))
    png = plot_fit(
        P, m, args.plot or out.with_suffix(".png"), f"{args.kind} fit of {args.data.name}"
    )
    print(m.fit_report.summary())
    print(f"wrote {out} and {png}")
    return 0
