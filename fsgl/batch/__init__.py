"""`fsgl batch`: many renders from one spec, on local worker processes or Ray actors.

    from fsgl.batch import run_batch
    summary = run_batch("sweep.toml", "out/sweep", workers=4)        # or ray=True / ray="ADDRESS"
    summary = run_batch({"batch": {"scenes": ["scene.toml"], "env_rotations": [0, 90]}}, "out/r")
"""

from fsgl.batch.jobs import Job, OutputOptions
from fsgl.batch.progress import BatchReport, BatchSummary
from fsgl.batch.run import run_batch
from fsgl.batch.spec import BatchSpec, load_spec

__all__ = ["BatchReport", "BatchSpec", "BatchSummary", "Job", "OutputOptions", "load_spec", "run_batch"]
