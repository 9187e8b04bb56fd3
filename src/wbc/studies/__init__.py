"""Studies at scale: seeded trials run by one runner on a local pool or Ray, into a table.

`Study` and `run_study` (`study`), the engines (`engines`), the append-only table with resume
(`table`), and the studies: the push map (`pushes`), Monte-Carlo robustness (`montecarlo`) and
ZMP-regulator gain studies (`gains`).
"""

from wbc.studies.engines import ENGINES, EngineError, LocalEngine, RayEngine, make_engine
from wbc.studies.study import Study, StudyError, StudyResult, run_study
from wbc.studies.table import StudyTable, TableError
from wbc.studies.trials import Trial, trial_id

__all__ = [
    "ENGINES",
    "EngineError",
    "LocalEngine",
    "RayEngine",
    "Study",
    "StudyError",
    "StudyResult",
    "StudyTable",
    "TableError",
    "Trial",
    "make_engine",
    "run_study",
    "trial_id",
]
