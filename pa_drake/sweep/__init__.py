"""Parameter studies: a sweep file expands into runs (:mod:`.spec`), each simulated on Dask
(:mod:`.engine`), their metrics gathered into a table and a summary (:mod:`.report`)."""

from pa_drake.sweep.engine import StudyOutcome, execute_run, run_study
from pa_drake.sweep.spec import RunSpec, Study, load_sweep

__all__ = ["RunSpec", "Study", "StudyOutcome", "execute_run", "load_sweep", "run_study"]
