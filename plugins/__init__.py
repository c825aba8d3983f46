"""Built-in plugins: sources (MER/PDS3, plain images, TOF captures) and the stages of
the rover (Di et al.) and TOF (McKinnon & Marshall) pipelines."""
