"""The paper reproduced (``ridesim study``): runs, optimisation, comparison with the printed values."""

from ridesim.study.run import StudyOptions, read_study, run_study

__all__ = ["StudyOptions", "read_study", "run_study"]
