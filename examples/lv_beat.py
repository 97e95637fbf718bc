"""The README's quickstart: one beat of the paper's simplified LV, its EF printed.

Run it with `python examples/lv_beat.py`; the tests import and run `main()`.
"""

from cardiokin.curves import ContractionCurve
from cardiokin.geometry import lv_cylinder
from cardiokin.measures.cylinder import cylinder_measures, ejection_fraction
from cardiokin.simulation import Simulation


def main() -> float:
    model = lv_cylinder(helix_endo=60.0, helix_epi=-60.0)  # 1,200 vertices, mm
    sim = Simulation(model, max_contraction=0.5,  # A^mc
                     curve=ContractionCurve.paper_fig5a(),  # c(t) over one cycle
                     cycle=1.0, dt=0.01, stiffness_iterations=10)
    sim.add_measure("V", lambda x: cylinder_measures(x, model)["V"])  # mm³ per frame
    rec = sim.run(cycles=1, progress=lambda done, total: None)
    ef = ejection_fraction(rec.measure("V"))
    print("EF", ef, "ms/frame", rec.ms_per_frame)
    return ef


if __name__ == "__main__":
    main()
