"""The paper's experiment, both modes, each cycle on its real-time budget, and the verdict: what
`camcoord experiment --realtime --modes paper improved` runs, from Python.

Run: python examples/paper_experiment.py [OUT [STEPS]]   (about two minutes; figures and metrics in OUT;
STEPS shortens the runs from the paper's 500)
"""

import sys

from camcoord_rs.experiment import run_modes
from camcoord_rs.scenario import load_scenario, paper_scenario_path
from camcoord_rs.summary import verdict_lines, verdict_table

out = sys.argv[1] if len(sys.argv) > 1 else "paper-experiment"
steps = int(sys.argv[2]) if len(sys.argv) > 2 else 500
scenario = load_scenario(paper_scenario_path()).with_changes({"planner": {"realtime": True}, "run": {"steps": steps}})
rows = run_modes(scenario, ["paper", "improved"], out)
print(verdict_table(rows))
print("\n".join(verdict_lines(rows)))
print(f"figures: {out}/modes.png and {out}/<mode>/fig*.png")
