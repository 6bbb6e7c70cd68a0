"""The shipped trial logs and the scripts that make or use them.

sr108/*.csv + .json are package data: they install as jaxship.shipped_logs
(pyproject.toml maps that package to datasets/sr108), and `jaxship fit
--default` finds them through importlib.resources. This folder itself is not
installed. generate.py regenerates
them; logger_sample/ (a raw logger export and its map file, made by
logger_sample.py) installs as jaxship.sample_logger (jaxship.samples); fit_sr108_bj.py and fit_kvlcc2.py refit the sr108-bj and kvlcc2-bj ship
files through identification.workflow.
"""
