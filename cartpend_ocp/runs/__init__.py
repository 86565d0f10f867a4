"""The runs room: run directories on disk, worker processes, and batches here or on Dask.

- :mod:`~cartpend_ocp.runs.rundir`: a run produced into a staging directory and committed
  atomically; :mod:`~cartpend_ocp.runs.record`: a run directory read back and drawn;
- :mod:`~cartpend_ocp.runs.workers`: worker processes (a crash fails its run alone);
- :mod:`~cartpend_ocp.runs.plan`, :mod:`~cartpend_ocp.runs.batch`: batches planned and run
  on a local pool; :mod:`~cartpend_ocp.runs.dask`: on a Dask cluster (an optional extra);
- :mod:`~cartpend_ocp.runs.report`: the markdown comparison of run directories.
"""
