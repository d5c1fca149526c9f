"""``fracmon paper``: reproduce the dissertation's chapters 3–5 from the project's own models.

See :mod:`.runner` for the part list and the runner, :mod:`.report` for the Markdown/figure
plumbing and the ``@part`` registration,
:mod:`.chapter3`, :mod:`.chapter4`, :mod:`.chapter5` for the parts and :mod:`.baselines` for the
comparison methods; the time-domain runs use the core simulator
(:mod:`fracmon_ros.core.simulation`).
"""

from .runner import PARTS, get_part, part_names, run_report

__all__ = ["PARTS", "get_part", "part_names", "run_report"]
