"""Stages of the rover pipeline (Di et al.): segment, classify, plane-fit, merge, shape."""
