"""Stages of the TOF rock-pile pipeline (McKinnon & Marshall)."""
