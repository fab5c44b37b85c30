"""The report kinds, one module each (``KIND = ReportKind(...)``), registered here by name."""

from __future__ import annotations

from ridesim.report.kinds import dyno, optimisation, run, study, sweep

KINDS = (run.KIND, sweep.KIND, optimisation.KIND, study.KIND, dyno.KIND)
