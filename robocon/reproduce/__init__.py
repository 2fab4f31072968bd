"""`robocon reproduce`: the thesis's measured tables, run again and set side by side with ours.

- ``thesis.toml``: the thesis's numbers (the only copy), a table each;
- ``experiments.py``: the declarative table of experiments (scenario, groups of settings,
  duration, measure, tabulation) and the firmware setting names they use;
- ``metrics.py``: what one run's world log gives (end error, line crossings, distance from
  the planned path, heading drift);
- ``runner.py``: the process pool, the seeds, the progress bar, the run folders;
- ``cluster.py``: the same runs as Ray tasks (``--ray``), their files shipped back;
- ``report.py``: NAME.json, NAME.md, NAME.png.

docs/FIDELITY.md ("Reproducing the thesis's tables") says what each experiment does and how
to read it.
"""

#: where ``robocon reproduce`` writes by default (here, so that the CLI's parser names it without
#: importing the runner and its experiments, 30 ms at every command's start)
DEFAULT_OUT = "out/reproduce"
