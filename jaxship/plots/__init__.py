"""jaxship's figures: one style (style.py: sizes, colours, the units-aware
labeller, the lazy backend), trajectory.py (track, time histories, measured
against simulated), manoeuvres.py (trial-report figures), linear.py (Bode,
linear against nonlinear), histories.py (paged grids of time histories) and
environment.py (wind/current arrows on the track, heading error and rudder use,
roll reduction).
Importing any of them neither imports pyplot nor changes matplotlib's backend."""
