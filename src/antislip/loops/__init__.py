"""Closed loops: one sampling instant, the one loop kernel, logs, faults and divergence.

Every closed-loop run of the package (learning, tracking, batches) goes through the kernel
here, so a single run and a batch member are the same code.
"""
