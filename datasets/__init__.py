"""The shipped trial logs and the scripts that make or use them.

sr108/*.csv + .json are package data: they install as jaxship.shipped_logs
(pyproject.toml maps that package to datasets/sr108), and `jaxship fit
--default` finds them through importlib.resources. This folder itself is not
installed. Each script is a module, run from the repository root:

    python -m datasets.generate                 # regenerates datasets/sr108
    python -m datasets.logger_sample            # datasets/logger_sample/ (jaxship.sample_logger)
    python -m datasets.fit_sr108_bj             # refits jaxship/ships/sr108-bj.toml
    python -m datasets.fit_kvlcc2               # kvlcc2-bj from the MARIN zigzags
    python -m datasets.fit_kvlcc2_mmg           # kvlcc2-mmg-fit (and --loo, --published)
    python -m datasets.kvlcc2_mmg_asymmetry     # the issue-14 asymmetry study
    python -m datasets.kvlcc2_mmg_identifiability

They fit through identification.workflow; shared code is imported as usual
(kvlcc2_data.py: the MARIN data and its preparation; generate.py's make_log;
the PRBS rudder sequence from identification.synthetic).
"""
