"""The result files: one writer per record type, above the experiments that make the records.

Experiments ([`antislip.experiments`][]) compute and return records (a
[`RunResult`][antislip.result.RunResult], a Monte Carlo
[`StudyResult`][antislip.experiments.montecarlo.StudyResult], a
[`SweepResult`][antislip.experiments.sweep.SweepResult], a
[`SuiteResult`][antislip.experiments.suite.SuiteResult], the reproduction's metrics) and the
figures of a record as ``{file name: figure}``; they never open a file for writing. Each
record type has its one writer here, which every caller uses (the command line, a script,
the reproduction):

* [`antislip.writers.run_files`][]: a learning run (``run.npz``, ``metrics.json``), a
  tracking run, an open-loop simulation, and a record's figures;
* [`antislip.writers.study_files`][]: a Monte Carlo study, a sweep, the benchmark suite;
* [`antislip.writers.run_folder`][]: what a long run keeps beside its result folder while
  it runs (checkpoints, the streamed full log), as observers of the chunk driver;
* [`antislip.writers.reproduction`][]: the reproduction's folder (figures, metrics.json,
  REPORT.md, its manifest);
* [`antislip.writers.export_files`][]: ``antislip export``'s folder (the controller as C99
  or ONNX).

Three records a user holds keep their own ``save(path)``, a thin call into the atomic
writers of [`antislip.io`][]: [`RunResult.save`][antislip.result.RunResult.save],
[`RunTable.save`][antislip.experiments.study.RunTable.save] and
[`DHPController.save`][antislip.control.dhp_controller.DHPController.save] (the weights file).
Every file is written atomically (a temporary file, fsync, rename) and without pickle.
"""
