"""``cp-walking campaign``: a Monte-Carlo study of the walk over plans x CP laws x sensor seeds
(x model-error draws x push scenarios), with success rates and Wilson intervals.

Modules:

* :mod:`~cp_walking.app.campaign.runs`: the run specs (one per plan, law, seed, draw, push
  scenario), ``--seeds``, the model-error draws, the run key and executing one run;
* :mod:`~cp_walking.app.campaign.store`: the finished runs, in memory or in SQLite (resumable);
* :mod:`~cp_walking.app.campaign.backends`: where the runs execute (local processes or Ray);
* :mod:`~cp_walking.app.campaign.stats`: the Wilson interval and the per-cell statistics;
* :mod:`~cp_walking.app.campaign.report`: the table, the JSON and the plot;
* :mod:`~cp_walking.app.campaign.cli`: the command (arguments, checks, resume, exit code).
"""
