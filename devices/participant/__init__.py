"""The simulated participant: a behaviour model of a person playing the block-copy game."""
