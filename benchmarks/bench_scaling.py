"""Cost against size (issue 9 item 4): wall time per step and memory per element of the
engine, from 1 000 to 200 000 elements (or what ``--sizes`` says), in 2D and 3D.

    .venv/bin/python benchmarks/bench_scaling.py                         # 1e3 … 2e5, 2D and 3D
    .venv/bin/python benchmarks/bench_scaling.py --sizes 1000,3000 --steps 200 --dims 2

The scene is a dense block of two-phase elements (the paper's grain and paste layer, Cs =
22 Pa, the default law two_phase_bingham with its coefficients) resting on a floor under gravity: every element touches its neighbours through the
paste, as in a slump fill, so the pair count per element is the production one. Each size
runs ``--warmup`` steps first (compilation, or loading the cached kernels, and the first
neighbour builds are not timed), then ``--steps`` timed steps through ``Simulation.run``
(neighbour rebuilds included, as they come).

Printed per size: elements, listed pairs per element (half list: each pair once), wall time per step, per
element-step (µs), the engine's arrays per element (bytes: state, pair list and its
history, wall history — what grows with N) and the resident memory growth per element
while building and running (RSS, bytes; includes allocator slack). Below the table, the
slope of log(wall per step) against log(N) per dimension: 1 means linear cost. The block
rests, so its timed steps may hold no neighbour rebuild; "build ms" times one rebuild (the
list and the history transfer) on its state apart, and its slope is printed too.

Run it on a quiet machine: on a shared one the timings are noise.
"""
from __future__ import annotations

import argparse
import math
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from scc_dem.contact import LAW_BINGHAM, two_phase_params  # noqa: E402
from scc_dem.paste.coefficients import LAW_DEFAULTS  # noqa: E402
from scc_dem.engine import Simulation, make_state  # noqa: E402
from scc_dem.engine.timestep import choose_time_step  # noqa: E402
from scc_dem.walls import Plane, WallSet  # noqa: E402

R, DELTA = 0.78e-3, 0.105e-3      # the paper's mean core radius and paste layer, m
RHO = 2560.0 + 2130.0 * 0.50 / 0.50   # ρ_s + ρ_p·V_pt/V_s: mass per core volume (PHYSICS §2), kg/m³
THICKNESS = 2 * (R + DELTA)        # 2D out-of-plane thickness, m


def block(n: int, dim: int, seed: int = 0):
    """About ``n`` elements on a square (cubic) lattice at 0.98 of the outer diameter —
    paste layers overlapping — as a block 2:1 wide to high (3D: 2:2:1), on z > 0."""
    spacing = 0.98 * 2 * (R + DELTA)
    if dim == 2:
        nz = max(1, round(math.sqrt(n / 2)))
        nx = max(1, round(n / nz))
        grid = np.stack(np.meshgrid(np.arange(nx), np.arange(nz), indexing="ij"), -1).reshape(-1, 2)
    else:
        nz = max(1, round((n / 4) ** (1 / 3)))
        nx = max(1, round(math.sqrt(n / nz)))
        grid = np.stack(np.meshgrid(np.arange(nx), np.arange(nx), np.arange(nz), indexing="ij"),
                        -1).reshape(-1, 3)
    pos = grid * spacing + (R + DELTA)
    pos[:, :-1] -= pos[:, :-1].mean(axis=0)
    rng = np.random.default_rng(seed)
    pos += rng.uniform(-0.01, 0.01, pos.shape) * R
    volume = math.pi * R**2 * THICKNESS if dim == 2 else 4.0 / 3.0 * math.pi * R**3
    return make_state(pos, R, layer=DELTA, mass=RHO * volume)


def array_bytes(sim: Simulation) -> int:
    """Bytes of every numpy array the simulation and its state hold (what grows with N)."""
    total = 0
    for obj in (sim, sim.state):
        for v in vars(obj).values():
            if isinstance(v, np.ndarray):
                total += v.nbytes
    return total


def rss_bytes() -> int:
    """Current resident set size (Linux /proc), else the peak from getrusage."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * resource.getpagesize()
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def measure(n: int, dim: int, steps: int, warmup: int) -> dict:
    rss0 = rss_bytes()
    st = block(n, dim)
    # the default law and coefficients (scc_dem/paste/coefficients.py): what a run costs
    d = LAW_DEFAULTS["two_phase_bingham"]
    p = two_phase_params(2000.0, 22.0, alpha0=d.alpha0, alpha1=d.alpha1, restitution=0.3,
                         viscosity=d.viscosity_pa_s, alpha_yield=d.yield_alpha,
                         thickness_2d=THICKNESS if dim == 2 else 0.0)
    ts = choose_time_step(LAW_BINGHAM, p, st.radius, st.layer, st.mass)
    walls = WallSet(dim).add("floor", Plane((0.0,) * dim, (0.0,) * (dim - 1) + (1.0,)))
    sim = Simulation(st, walls, LAW_BINGHAM, p, ts, gravity=(0.0,) * (dim - 1) + (-9.81,))
    sim.run(steps=warmup)
    t0 = time.perf_counter()
    status = sim.run(steps=steps)
    wall = time.perf_counter() - t0
    # the block rests, so its run may hold no rebuild: time the neighbour build (list and
    # history transfer) on its state apart, the O(N) part a flowing sample adds
    from scc_dem.engine.neighbors import build_neighbor_list, transfer_history
    reps = 5
    t1 = time.perf_counter()
    for _ in range(reps):
        ns, nj = build_neighbor_list(st.position, st.radius, sim.reach, sim.cell_size)
        transfer_history(sim._nb_start, sim._nb_j, sim._hist_t, sim._hist_r, sim._hist_b, ns, nj)
    build = (time.perf_counter() - t1) / reps
    return {"build_ms": 1e3 * build, "dim": dim, "n": st.n, "pairs": len(sim._nb_j) / st.n, "steps": steps,
            "wall_per_step": wall / steps, "us_per_element_step": 1e6 * wall / (steps * st.n),
            "array_bytes": array_bytes(sim) / st.n, "rss_bytes": (rss_bytes() - rss0) / st.n,
            "rebuilds": status.rebuilds}


def slope(rows, key: str = "wall_per_step") -> float | None:
    if len(rows) < 2:
        return None
    x = np.log([r["n"] for r in rows])
    y = np.log([r[key] for r in rows])
    return float(np.polyfit(x, y, 1)[0])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="1000,3000,10000,30000,100000,200000")
    ap.add_argument("--dims", default="2,3")
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--warmup", type=int, default=50)
    args = ap.parse_args(argv)
    sizes = [int(float(s)) for s in args.sizes.split(",")]
    dims = [int(d) for d in args.dims.split(",")]
    head = (f"{'dim':>3} {'elements':>9} {'pairs/el':>8} {'steps':>6} {'ms/step':>9} "
            f"{'µs/el-step':>10} {'arrays B/el':>11} {'RSS B/el':>9} {'rebuilds':>8} "
            f"{'build ms':>8} {'µs/el':>6}")
    print(head)
    print("-" * len(head))
    by_dim = {}
    for dim in dims:                    # load the kernels and the allocator's pools first
        measure(200, dim, 5, 5)
    for dim in dims:
        for n in sizes:
            r = measure(n, dim, args.steps, args.warmup)
            by_dim.setdefault(dim, []).append(r)
            print(f"{r['dim']:>3} {r['n']:>9} {r['pairs']:>8.2f} {r['steps']:>6} "
                  f"{1e3 * r['wall_per_step']:>9.3f} {r['us_per_element_step']:>10.3f} "
                  f"{r['array_bytes']:>11.0f} {r['rss_bytes']:>9.0f} {r['rebuilds']:>8} "
                  f"{r['build_ms']:>8.2f} {1e3 * r['build_ms'] / r['n']:>6.3f}",
                  flush=True)
    for dim, rows in by_dim.items():
        s = slope(rows)
        if s is not None:
            b = slope(rows, "build_ms")
            print(f"{dim}D: wall per step ∝ N^{s:.2f}, a rebuild ∝ N^{b:.2f} over "
                  f"{rows[0]['n']}–{rows[-1]['n']} elements (1 = linear)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
