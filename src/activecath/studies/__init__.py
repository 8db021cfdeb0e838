"""The studies layer: questions asked of many solves.

- :mod:`.compare` (with :mod:`.report` and :mod:`.figures`): every model side by side on one
  design, the paper's Fig. 9 and Table II;
- :mod:`.sweep`: design x actuation sweeps on dask, to Parquet;
- :mod:`.vessels`: coronary vessels, design-for, navigation;
- :mod:`.calibration`: recordings, replay with wire friction history, fitting to a robot.
"""
