"""The shipped trial logs and the scripts that make or use them.

sr108/*.csv + .json are package data (installed with jaxship; `jaxship fit
--default` finds them through importlib.resources). generate.py regenerates
them; fit_sr108_bj.py and fit_kvlcc2.py refit the sr108-bj and kvlcc2-bj ship
files through identification.workflow.
"""
