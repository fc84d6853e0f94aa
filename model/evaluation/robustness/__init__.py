"""Robustness benchmark: the model on clean synthetic test rooms and on each scan perturbation.

``conditions`` turns one generated room into its perturbed form (one small function per
condition); ``runner`` decodes and scores every (condition, room, modality) and reports each
condition against the clean rooms of the same run. ``bench/bench_robustness.py`` is its CLI.
"""
