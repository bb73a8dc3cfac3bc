"""Synthetic changing indoor scenes written in the 3RScan format (``rio3d synth``)."""

GENERATOR_VERSION = 1
"""Bumped whenever the generator's output changes, so that cached datasets are remade."""
