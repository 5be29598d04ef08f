"""PNG plots of one run file and of a sweep (matplotlib, Agg backend, no display).

:func:`plot_run` draws what the run file holds and skips what it lacks:

- ``<run>_profile.png`` (slump): the final height profile of the deposit, with the
  Roussel–Coussot pancake of the same spread and the same volume (the profile's own
  integral) dashed, as a reference;
- ``<run>_history.png`` (slump): spread diameter and deposit height against time;
- ``<run>_discharge.png`` (V-funnel): discharged mass against time;
- ``<run>_snapshot_<t>s.png`` (any kind with position frames): the elements at the
  frames nearest the chosen times, side view (x–z); 2D as circles of the outer radius,
  3D as a scatter coloured by y.

:func:`plot_sweep` draws D/D0 and H_s/H0 against a swept value (the paper's Figs 9, 10).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402

from scc_dem import measure, references  # noqa: E402
from scc_dem.output.hdf5 import read_run  # noqa: E402


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def _outer_radius(run, frame) -> np.ndarray | None:
    if "radius" in frame:
        radius = frame["radius"]
    elif "radius" in run["constants"]:
        radius = run["constants"]["radius"]
    else:
        return None
    return radius + (run["paste_layer_thickness"] or 0.0)


def _final_profile(run):
    """(coordinate, height) of the final deposit: from the results if the run stored
    them (``profile_position_m`` and ``profile_height_m``), else from the last frame."""
    res = run["results"]
    if "profile_position_m" in res and "profile_height_m" in res:
        return np.asarray(res["profile_position_m"]), np.asarray(res["profile_height_m"])
    if len(run["frame_times"]) == 0 or "position" not in run["fields"]:
        return None
    frame = run["frame"](-1)
    r = _outer_radius(run, frame)
    if r is None:
        return None
    return measure.height_profile(frame["position"], r, run["dimension"])


def _plot_profile(run, out: Path) -> Path | None:
    prof = _final_profile(run)
    if prof is None:
        return None
    x, h = prof
    ok = np.isfinite(h)
    x, h = x[ok], h[ok]
    if len(x) < 2:
        return None
    dim = run["dimension"]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(x * 1e3, h * 1e3, "o-", ms=3, label="deposit (highest top per bin)")
    spread = run["results"].get("spread_diameter_mm")
    spread = spread / 1e3 if spread is not None else None
    width = float(np.median(np.diff(np.sort(x))))
    covered = x[h > 0]
    if dim == 3:
        amount = float(np.sum(2 * math.pi * np.abs(x) * h) * width)  # volume, m³
        spread = spread or (2 * (float(covered.max()) + width / 2) if len(covered) else None)
    else:
        amount = float(np.sum(h) * width)  # cross-section area, m²
        spread = spread or (float(covered.max() - covered.min()) + width if len(covered) else None)
    if amount > 0 and spread:
        # tau0/(rho g) fixed by spread and amount; rho = g = 1 gives it directly
        fn = references.pancake_yield_stress_3d if dim == 3 else references.pancake_yield_stress_2d
        t = fn(spread, 1.0, 1.0, amount)
        xr = np.linspace(-spread / 2, spread / 2, 400) if dim == 2 else np.linspace(0, spread / 2, 200)
        ax.plot(xr * 1e3, references.pancake_profile(xr, t, 1.0, 1.0, spread) * 1e3, "--", color="0.4",
                label="Roussel–Coussot pancake, same spread and volume")
    ax.set_xlabel("distance from the centre r (mm)" if dim == 3 else "x − x_c (mm)")
    ax.set_ylabel("height (mm)")
    ax.set_ylim(bottom=0)
    ax.set_title(f"{out.name.removesuffix('_profile.png')}: final height profile")
    ax.legend(fontsize=8)
    return _save(fig, out)


def _plot_history(run, out: Path) -> Path | None:
    obs = run["observables"]
    panels = [(k, lbl) for k, lbl in (("spread_diameter", "spread D (mm)"), ("deposit_height", "height (mm)"))
              if k in obs and len(obs[k]["time"])]
    if not panels:
        return None
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 2.6 * len(panels)), sharex=True, squeeze=False)
    for ax, (key, label) in zip(axes[:, 0], panels):
        ax.plot(obs[key]["time"], obs[key]["value"] * 1e3)
        ax.set_ylabel(label)
        if key == "spread_diameter" and np.nanmax(obs[key]["value"]) >= 0.5:
            ax.axhline(500, color="0.6", lw=0.8, ls=":")
    axes[-1, 0].set_xlabel("time (s)")
    axes[0, 0].set_title(f"{out.name.removesuffix('_history.png')}: spread and height")
    return _save(fig, out)


def _plot_discharge(run, out: Path) -> Path | None:
    obs = run["observables"].get("mass_left")
    if obs is None or len(obs["time"]) == 0:
        return None
    total = run["results"].get("total_mass_kg") or float(obs["value"][0])
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(obs["time"], total - obs["value"])
    t_v = run["results"].get("flow_time_s")
    if t_v is not None:
        ax.axvline(t_v, color="0.5", ls="--", lw=0.8, label=f"flow time {t_v:.2f} s")
        ax.legend(fontsize=8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("discharged mass (kg)")
    ax.set_ylim(bottom=0)
    ax.set_title(f"{out.name.removesuffix('_discharge.png')}: V-funnel discharge")
    return _save(fig, out)


def _snapshot_limits(run, picks):
    """Common axis limits (x0, x1, z0, z1) over the frames to draw, so that a series of
    snapshots shares one scale."""
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    for i in picks:
        frame = run["frame"](i)
        r = _outer_radius(run, frame)
        pad = 0.0 if r is None else float(np.max(r))
        xz = frame["position"][:, [0, -1]]
        lo = np.minimum(lo, xz.min(axis=0) - pad)
        hi = np.maximum(hi, xz.max(axis=0) + pad)
    lo[1] = min(lo[1], 0.0)
    return lo[0], hi[0], lo[1], hi[1]


def _plot_snapshot(run, i: int, limits, out: Path) -> Path:
    frame = run["frame"](i)
    pos = frame["position"]
    r = _outer_radius(run, frame)
    speed = np.linalg.norm(frame["velocity"], axis=1) if "velocity" in frame else None
    x0, x1, z0, z1 = limits
    aspect = (z1 - z0) / max(x1 - x0, 1e-12)
    fig, ax = plt.subplots(figsize=(8, float(np.clip(8 * aspect + 1.2, 2.5, 9))), layout="constrained")
    if run["dimension"] == 2:
        r = np.full(len(pos), 1e-3) if r is None else r
        coll = EllipseCollection(2 * r, 2 * r, np.zeros(len(pos)), units="xy", offsets=pos,
                                 offset_transform=ax.transData, linewidths=0)
        if speed is not None:
            coll.set_array(speed)
            coll.set_clim(0.0, max(float(speed.max()), 1e-9))
            fig.colorbar(coll, ax=ax, label="speed (m/s)", shrink=0.8)
        ax.add_collection(coll)
    else:
        order = np.argsort(pos[:, 1])  # far side first, near side drawn on top
        points_per_m = 6.8 * 72 / max(x1 - x0, 1e-12)  # roughly: the axes span ~6.8 in
        size = 4.0 if r is None else (2 * r[order] * points_per_m) ** 2
        sc = ax.scatter(pos[order, 0], pos[order, 2], c=pos[order, 1], s=size, cmap="viridis", linewidths=0)
        fig.colorbar(sc, ax=ax, label="y (m)", shrink=0.8)
    ax.set_xlim(x0, x1)
    ax.set_ylim(z0, z1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"t = {run['frame_times'][i]:.3f} s")
    return _save(fig, out)


def plot_run(h5_path: str | Path, out_dir: str | Path | None = None,
             snapshot_times: Sequence[float] | None = None) -> list[Path]:
    """Draw the plots of run file ``h5_path`` into ``out_dir`` (default: beside it) and
    return their paths. ``snapshot_times`` (s) picks the nearest frames (default: the
    first, middle and last frame); a plot whose data the file lacks is skipped."""
    h5_path = Path(h5_path)
    run = read_run(h5_path)
    out_dir = h5_path.parent if out_dir is None else Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = h5_path.stem
    made: list[Path | None] = []
    if run["kind"] == "slump":
        made.append(_plot_profile(run, out_dir / f"{stem}_profile.png"))
        made.append(_plot_history(run, out_dir / f"{stem}_history.png"))
    if run["kind"] == "vfunnel":
        made.append(_plot_discharge(run, out_dir / f"{stem}_discharge.png"))
    times = run["frame_times"]
    if "position" in run["fields"] and len(times):
        if snapshot_times is None:
            picks = sorted({0, len(times) // 2, len(times) - 1})
        else:
            picks = sorted({int(np.argmin(np.abs(times - t))) for t in snapshot_times})
        limits = _snapshot_limits(run, picks)
        for i in picks:
            made.append(_plot_snapshot(run, i, limits, out_dir / f"{stem}_snapshot_{times[i]:.3f}s.png"))
    return [p for p in made if p is not None]


def plot_sweep(rows: Sequence[dict], key: str, out_path: str | Path) -> Path:
    """Two panels, relative spread D/D0 and relative slump H_s/H0 against ``rows[i][key]``
    (rows are result objects; rows lacking the key or a value are left out)."""
    out_path = Path(out_path)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    for ax, name, label in ((axes[0], "relative_spread", "relative spread D/D0"),
                            (axes[1], "relative_slump", "relative slump H_s/H0")):
        pts = sorted((float(r[key]), float(r[name])) for r in rows
                     if r.get(key) is not None and r.get(name) is not None)
        if pts:
            xs, ys = zip(*pts)
            ax.plot(xs, ys, "o-")
        ax.set_xlabel(key)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    out_path.parent.mkdir(parents=True, exist_ok=True)
    return _save(fig, out_path)
