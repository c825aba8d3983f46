"""Synthetic mission archives with exact ground truth (``rockcat synth``)."""
