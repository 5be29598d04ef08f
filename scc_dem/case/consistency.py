"""Checks across sections of a built case: values that are each fine but contradict each
other once the mix, the coarse graining and the test are put together (a frame interval
longer than the run, an outlet narrower than the largest grain, a coarse-grain factor that
leaves too few elements across an opening). A scene calls these from its ``case_check``
(``scenes.base.Scene``); they report through the loader's ``Checker``, one line each."""
from __future__ import annotations

from pathlib import Path

from .schema import Checker

#: An opening (the V-funnel's outlet, the cone's top) narrower than this many of the largest
#: coarse-grained elements jams for reasons of the coarse graining, not of the concrete: one
#: element at a time at best. (Two to three across may still be wanted: a study of jamming.)
MIN_ELEMENTS_ACROSS = 2.0


def largest_grain_m(case) -> float:
    """Diameter of the largest aggregate grain of the mix (unscaled), m."""
    m = case.mix
    if m.grading == "classes":
        return max(m.class_diameters_mm) * 1e-3
    return m.aggregate_max_diameter_mm * 1e-3


def largest_element_m(case) -> float:
    """Outer diameter of the largest element as simulated: (grain + 2 δ) × coarse_grain, m."""
    s = case.simulation.coarse_grain
    return (largest_grain_m(case) + 2.0 * case.mix_result.paste_layer_thickness_m) * s


def check_initial(case, c: Checker) -> None:
    """``[initial] state`` names a file that exists (relative to the case file's folder)."""
    state = case.initial.state if case.initial is not None else None
    if not state:
        return
    p = Path(state)
    if not p.is_absolute() and case.path is not None:
        p = Path(case.path).parent / p
    if not p.is_file():
        c.problem("initial.state", f"no such file {p} (expected an sccdem run file or a "
                                   f"LAMMPS data file)")


def check_frame_interval(case, run_s: float, c: Checker) -> None:
    """Frames every output.frame_interval_s: longer than the run, only the first is written."""
    dt = case.output.frame_interval_s
    if dt > 0 and run_s > 0 and dt > run_s:
        c.problem("output.frame_interval_s",
                  f"{dt:g} s is longer than the run ({run_s:g} s): only the first frame would "
                  f"be written (expected at most {run_s:g} s, or 0 for no frames)")


def check_opening(case, width_m: float, what: str, width_key: str, c: Checker) -> None:
    """An opening ``width_m`` wide must pass the largest grain (else ``width_key`` is wrong)
    and, as coarse-grained, hold MIN_ELEMENTS_ACROSS of the largest elements (else
    simulation.coarse_grain is too large)."""
    grain = largest_grain_m(case)
    if width_m <= grain:
        c.problem(width_key, f"{width_m * 1e3:g} mm is narrower than the largest grain "
                             f"({grain * 1e3:g} mm): nothing could pass {what} (expected "
                             f"more than {grain * 1e3:g} mm)")
        return
    element = largest_element_m(case)
    across = width_m / element
    s = case.simulation.coarse_grain
    if across < MIN_ELEMENTS_ACROSS and s > 1:
        s_max = s * across / MIN_ELEMENTS_ACROSS
        c.problem("simulation.coarse_grain",
                  f"{s:g} leaves {across:.1f} elements across {what} ({width_m * 1e3:g} mm; "
                  f"largest element {element * 1e3:.3g} mm): it would jam because of the "
                  f"coarse graining (expected at most {s_max:.3g}, for "
                  f"{MIN_ELEMENTS_ACROSS:g} elements across)")
