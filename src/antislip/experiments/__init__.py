"""Experiments on top of the loops: learning, tracking, batches, Monte Carlo studies, the
reproduction of Section 4, metrics, plots and the baselines' design procedure."""
