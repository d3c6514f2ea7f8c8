"""Shaking: a learned reach-and-shake skill and how fast a shake it can hold."""
