#!/usr/bin/env python3
"""Where a run's time goes (issue 10 item 1): one real scene, run as ``sccdem run`` runs it,
its time split into set-up, the compiled chunks, observers (writers, monitors, scheduled
actions), guards; and, inside the chunks, neighbour build, pair pass, walls and integration.

    .venv/bin/python benchmarks/profile_step.py cases/bench_settle.toml --set test.steps=4000
    .venv/bin/python benchmarks/profile_step.py cases/slump_N3.toml --set simulation.coarse_grain=1 --set test.strike_off=false \\
        --set test.fill_settle_time_s=0.05 --set test.lift_time_s=0.1 --set test.max_time_s=0.05

How: ``Simulation.run``'s compiled ``advance`` is wrapped; every ``--sample``-th chunk runs
instead through a Python copy of ``advance`` (the same kernels, the same order, the same
result to the last bit) that times each phase. The phases are therefore measured on the
real state at the real moments of the run; the Python copy's overhead per call (a few µs
per kernel call) is in the 'python overhead' line, not in the phases. Listed pairs are
classified at the end of each sampled chunk: core contact (s_n < 0), paste only (0 ≤ s_n
and the pair interacts: zones B–C, bridges), listed but apart (the skin and the rupture
reach). ``--markdown`` prints the table as markdown (docs/performance.md).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

# The profile is of one thread (the per-phase timing drives the kernels one call at a time
# from Python): with more threads in Numba's pool, its OpenMP workers spin between those
# calls and take the machine's second core (measured: a second thread at 60 % of a core).
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scc_dem.contact.params import LAW_BINGHAM, LAW_HOOKE, LAW_TAGS, LAW_TWO_PHASE  # noqa: E402
from scc_dem.engine import forces as F  # noqa: E402
from scc_dem.engine import integrate as I  # noqa: E402
from scc_dem.engine import neighbors as NB  # noqa: E402
from scc_dem.engine import simulation as S  # noqa: E402


@njit(cache=True, error_model="numpy", fastmath=F.FAST, parallel=True)
def _pairs_only(law, p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass, force, torque,
                nb_start, nb_j, hist_t, hist_r, hist_b, mof, status, fbuf, tbuf):
    # the law as a compile-time constant, as in forces' per-law kernels; the force pass
    # without walls (timed apart below, serially: at threads > 1 the run's pass does each
    # chunk's walls inside its chunk)
    no_walls = (np.zeros(0, np.int64), np.zeros((0, 6)), np.zeros((0, 3)), np.zeros((0, 3)),
                np.zeros(0, np.uint8), np.zeros(1, np.int64), np.zeros(0, np.int64),
                np.zeros((pos.shape[0], 0, pos.shape[1])),
                np.zeros((pos.shape[0], 0, omega.shape[1])),
                np.zeros((pos.shape[0], 0), np.int8))
    no_wall_force = np.zeros((0, 3))
    # at one thread (this profile's) the table only says "one chunk"; with more the spills
    # would stay in fbuf (forces.merge_spills)
    chunks = F.balanced_chunks(nb_start, nb_j, pos, radius, layer, fbuf.shape[0])
    if law == LAW_HOOKE:
        return F._force_pass(LAW_HOOKE, p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass,
                            force, torque, nb_start, nb_j, hist_t, hist_r, hist_b, no_walls, mof,
                            status, fbuf, tbuf, no_wall_force, chunks)
    elif law == LAW_BINGHAM:
        return F._force_pass(LAW_BINGHAM, p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass,
                            force, torque, nb_start, nb_j, hist_t, hist_r, hist_b, no_walls, mof,
                            status, fbuf, tbuf, no_wall_force, chunks)
    return F._force_pass(LAW_TWO_PHASE, p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass,
                        force, torque, nb_start, nb_j, hist_t, hist_r, hist_b, no_walls, mof,
                        status, fbuf, tbuf, no_wall_force, chunks)


@njit(cache=True, error_model="numpy", fastmath=F.FAST)
def _walls_only(law, p, dt, pos, vel, omega, radius, layer, mass, force, torque, w_type, w_geom,
                w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b, mof, status, w_force):
    if law == LAW_HOOKE:
        F._walls(LAW_HOOKE, p, dt, pos, vel, omega, radius, layer, mass, force, torque, w_type,
                 w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b, mof, status,
                 w_force, 0, pos.shape[0])
    elif law == LAW_BINGHAM:
        F._walls(LAW_BINGHAM, p, dt, pos, vel, omega, radius, layer, mass, force, torque, w_type,
                 w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b, mof, status,
                 w_force, 0, pos.shape[0])
    else:
        F._walls(LAW_TWO_PHASE, p, dt, pos, vel, omega, radius, layer, mass, force, torque,
                 w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b, mof,
                 status, w_force, 0, pos.shape[0])


PHASES = ("integration", "neighbour build", "pair pass", "walls", "python overhead")


class Profile:
    def __init__(self, sample: int):
        self.sample = sample
        self.chunks = 0
        self.t = {k: 0.0 for k in ("compiled", "sampled", "observers", "guards", "run",
                                   "warm-up")}
        self.steps = {"compiled": 0, "sampled": 0}
        self.phase = {k: 0.0 for k in PHASES}
        self.rebuilds = {"compiled": 0, "sampled": 0}
        self.pairs = []          # (elements, listed, core, paste)
        self.n = 0
        self.warm = False
        # per Simulation (a scene's prelude runs its own, one per settling pass, before the
        # run's): [order, elements at its first run() call, steps, wall s], kept on the
        # instance too (an id() could be reused once a finished pass is collected)
        self.sims = []

    def timed_advance(self, n_steps, law_tag, p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass,
                      inertia, force, torque, nb_start, nb_j, hist_t, hist_r, hist_b,
                      pos_at_build, half_skin, reach, cell_size, w_type, w_geom, w_offset, w_vel,
                      w_active, w_start, w_idx, w_offset_at_build, hw_t, hw_r, hw_b, mof, status,
                      fbuf, tbuf, w_force, w_impulse):
        """``integrate.advance`` step by step from Python, timing each phase."""
        law = next(k for k, t in LAW_TAGS.items() if type(t) is type(law_tag))
        pc = time.perf_counter
        ph = self.phase
        t_all = pc()
        rebuilds = 0
        half = 0.5 * dt
        done = n_steps
        kick_drift, half_kick = I.kick_drift, I.half_kick
        build, transfer = NB.build_neighbor_list, NB.transfer_history
        for s in range(n_steps):
            t0 = pc()
            moved = kick_drift(pos, vel, omega, force, torque, mass, inertia,
                               half if s == 0 else dt, dt, pos_at_build, half_skin)
            w_offset += dt * w_vel
            t1 = pc()
            ph["integration"] += t1 - t0
            if moved or NB.walls_moved(w_offset, w_offset_at_build, half_skin):
                if not I.all_finite(pos):
                    status[0] = F.STATUS_NONFINITE
                    done = s
                    break
                new_start, new_j = build(pos, radius, reach, cell_size)
                hist_t, hist_r, hist_b = transfer(nb_start, nb_j, hist_t, hist_r, hist_b,
                                                  new_start, new_j)
                nb_start, nb_j = new_start, new_j
                w_start, w_idx = NB.build_wall_candidates(pos, radius, reach, w_type, w_geom,
                                                          w_offset, w_active)
                pos_at_build[:, :] = pos
                w_offset_at_build[:, :] = w_offset
                rebuilds += 1
                t2 = pc()
                ph["neighbour build"] += t2 - t1
                t1 = t2
            _pairs_only(law, p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass, force,
                        torque, nb_start, nb_j, hist_t, hist_r, hist_b, mof, status, fbuf, tbuf)
            ok = status[0] == F.STATUS_OK
            t2 = pc()
            ph["pair pass"] += t2 - t1
            if ok:
                _walls_only(law, p, dt, pos, vel, omega, radius, layer, mass, force, torque,
                            w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r,
                            hw_b, mof, status, w_force)
            w_impulse += dt * w_force
            t3 = pc()
            ph["walls"] += t3 - t2
            if status[0] != F.STATUS_OK:
                done = s + 1
                break
        else:
            t0 = pc()
            half_kick(vel, omega, force, torque, mass, inertia, half)
            ph["integration"] += pc() - t0
        wall = pc() - t_all
        self._classify(pos, radius, layer, nb_start, nb_j, hist_b)
        return wall, (done, rebuilds, nb_start, nb_j, hist_t, hist_r, hist_b, w_start, w_idx)

    def _classify(self, pos, radius, layer, nb_start, nb_j, hist_b):
        n = pos.shape[0]
        rows = np.repeat(np.arange(n), np.diff(nb_start))
        d = np.linalg.norm(pos[rows] - pos[nb_j], axis=1)
        s_n = d - radius[rows] - radius[nb_j]
        core = int(np.sum(s_n < 0))
        paste = int(np.sum((s_n >= 0) & ((s_n < layer[rows] + layer[nb_j]) | (hist_b != 0))))
        # index locality: the mean |i − j| of the listed pairs over N (cell order: ≈ the
        # cells' share of one slab; random order: 1/3)
        spread = float(np.mean(np.abs(nb_j - rows))) / n if len(nb_j) else 0.0
        self.pairs.append((n, len(nb_j), core, paste, spread))

    def install(self):
        prof = self
        compiled = S.advance

        def advance(n_steps, *args):
            prof.chunks += 1
            if prof.sample > 0 and prof.chunks % prof.sample == 0:
                if not prof.warm:   # compile the wrappers on copies, untimed
                    prof.warm = True
                    copies = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
                    saved = dict(prof.phase), list(prof.pairs)
                    t0 = time.perf_counter()
                    prof.timed_advance(1, *copies)
                    prof.t["warm-up"] += time.perf_counter() - t0
                    prof.phase, prof.pairs = saved
                before = dict(prof.phase)
                wall, out = prof.timed_advance(n_steps, *args)
                # the overhead line: what the Python loop adds beyond the kernels it calls
                prof.phase["python overhead"] = before["python overhead"] + (
                    wall - sum(prof.phase[k] - before[k] for k in PHASES[:-1]))
                prof.t["sampled"] += wall
                prof.steps["sampled"] += int(out[0])
                prof.rebuilds["sampled"] += int(out[1])
            else:
                t0 = time.perf_counter()
                out = compiled(n_steps, *args)
                prof.t["compiled"] += time.perf_counter() - t0
                prof.steps["compiled"] += int(out[0])
                prof.rebuilds["compiled"] += int(out[1])
            prof.n = args[6].shape[0]
            return out

        S.advance = advance
        for name, key in (("_fire_events", "observers"), ("_check_status", "guards"),
                          ("_check_energy", "guards"), ("run", "run")):
            orig = getattr(S.Simulation, name)

            def wrapped(self, *a, _orig=orig, _key=key, **k):
                t0 = time.perf_counter()
                step0, warm0 = self.step, prof.t["warm-up"]
                if _key == "run" and getattr(self, "_profile_record", None) is None:
                    self._profile_record = [len(prof.sims), int(self.state.n), 0, 0.0]
                    prof.sims.append(self._profile_record)
                try:
                    return _orig(self, *a, **k)
                finally:
                    dt_wall = time.perf_counter() - t0
                    prof.t[_key] += dt_wall
                    if _key == "run":
                        rec = self._profile_record
                        rec[2] += self.step - step0
                        # the profiler's own compilation is not the simulation's
                        rec[3] += dt_wall - (prof.t["warm-up"] - warm0)
            setattr(S.Simulation, name, wrapped)


def profile_case(path: str, sets: list[str], sample: int) -> dict:
    from scc_dem.case import load_case
    from scc_dem.scenes import scene
    with tempfile.TemporaryDirectory() as tmp:
        base = [f"output.directory={tmp}"]
        case = load_case(path, base + list(sets))
        from scc_dem.engine.simulation import resolve_threads
        if resolve_threads(case.simulation.threads) != 1:
            # its Python copy of advance runs the one-thread kicks, which do not add the
            # force pass's spills of a chunked run: a two-thread case would lose forces
            raise SystemExit("profile_step.py profiles one thread (its copy of the step has "
                             "the one-thread kicks); drop simulation.threads or set it to 1, "
                             "and time two threads with bench_settle.py or bench_scene.py")
        kind = scene(case.test.kind)
        # compile (or load from the cache) first: a tiny copy of the same case is not enough
        # for the scenes' other kernels, so this warms only the engine through the profiler
        prof = Profile(sample)
        prof.install()
        t0 = time.perf_counter()
        res = kind.run(case)
        total = time.perf_counter() - t0
    return {"case": Path(path).name, "sets": sets, "total": total, "prof": prof, "result": res}


def table(r: dict, markdown: bool) -> str:
    prof: Profile = r["prof"]
    t = prof.t
    steps = prof.steps["compiled"] + prof.steps["sampled"]
    in_chunks = t["compiled"] + t["sampled"]
    sampled_kernels = sum(prof.phase[k] for k in PHASES[:-1])
    # scale the sampled phases to the compiled chunks' time (the Python copy adds overhead)
    per_step = t["compiled"] / max(prof.steps["compiled"], 1)
    res = r["result"]
    total = r["total"] - t["warm-up"]       # the profiler's own compilation is not the run's
    lines = []
    head = f"{r['case']} {' '.join(r['sets'])}".strip()
    n = res.get("elements", prof.n)
    lines.append(f"### {head}")
    lines.append("")
    lines.append(f"{n} elements (at the end), {steps} steps, {res.get('dimension')}D, "
                 f"wall {total:.1f} s (the profiler's compilation, {t['warm-up']:.0f} s, "
                 f"excluded); compiled chunks {per_step * 1e3:.3f} ms/step = "
                 f"{n / per_step / 1e6:.2f} M particle-steps/s; rebuild every "
                 f"{steps / max(prof.rebuilds['compiled'] + prof.rebuilds['sampled'], 1):.1f} steps")
    lines.append("")
    rows = [("set-up (fill, assembly, writer)", r["total"] - t["run"])]
    rows.append(("chunks (advance)", in_chunks))
    rows.append(("observers, schedule, writers", t["observers"]))
    rows.append(("guards (status, energy)", t["guards"]))
    rows.append(("run loop rest (Python)",
                 t["run"] - t["warm-up"] - in_chunks - t["observers"] - t["guards"]))
    lines.append("| part of the run | s | share |" if markdown else f"{'part':40s} {'s':>8} {'share':>6}")
    if markdown:
        lines.append("|---|---:|---:|")
    for name, v in rows:
        lines.append(f"| {name} | {v:.2f} | {v / total:.1%} |" if markdown
                     else f"{name:40s} {v:8.2f} {v / total:6.1%}")
    if len(prof.sims) > 1:
        # a scene with a prelude (the brim-full fill's settling passes): each simulation's
        # share, so the fill and the test itself are seen apart
        lines.append("")
        lines.append("| simulation | elements at its start | steps | wall s (in run()) | share |"
                     if markdown else f"{'simulation':40s} {'elements':>8} {'steps':>9} {'s':>8} {'share':>6}")
        if markdown:
            lines.append("|---|---:|---:|---:|---:|")
        recs = prof.sims
        for k, (order, n0, st, w) in enumerate(recs):
            name = "the run" if k == len(recs) - 1 else f"prelude pass {k + 1}"
            lines.append(f"| {name} | {n0} | {st} | {w:.1f} | {w / total:.1%} |" if markdown
                         else f"{name:40s} {n0:8d} {st:9d} {w:8.1f} {w / total:6.1%}")
    lines.append("")
    lines.append(f"inside the chunks (sampled: {prof.steps['sampled']} steps in every "
                 f"{prof.sample}th chunk):")
    lines.append("")
    lines.append("| phase | µs/step | share of kernels |" if markdown
                 else f"{'phase':40s} {'µs/step':>8} {'share':>6}")
    if markdown:
        lines.append("|---|---:|---:|")
    ns = max(prof.steps["sampled"], 1)
    for k in PHASES:
        v = prof.phase[k]
        share = f"{v / sampled_kernels:.1%}" if k != "python overhead" else "-"
        lines.append(f"| {k} | {1e6 * v / ns:.1f} | {share} |" if markdown
                     else f"{k:40s} {1e6 * v / ns:8.1f} {share:>6}")
    if prof.pairs:
        a = np.array(prof.pairs, float)
        lines.append("")
        lines.append(f"listed pairs per element {np.mean(a[:, 1] / a[:, 0]):.2f} (half list); "
                     f"of them core contacts {np.mean(a[:, 2] / a[:, 1]):.1%}, paste only "
                     f"{np.mean(a[:, 3] / a[:, 1]):.1%}, apart "
                     f"{np.mean(1 - (a[:, 2] + a[:, 3]) / a[:, 1]):.1%}; index spread "
                     f"mean |i - j| / N = {np.mean(a[:, 4]):.3f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("case")
    ap.add_argument("--set", action="append", default=[], dest="sets", metavar="KEY=VALUE")
    ap.add_argument("--sample", type=int, default=4, help="time the phases in every Nth chunk")
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args(argv)
    r = profile_case(args.case, args.sets, args.sample)
    print(table(r, args.markdown))
    return 0


if __name__ == "__main__":
    sys.exit(main())
