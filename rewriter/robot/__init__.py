"""The numerics of a robot: signatures, kinematic models, drives, fake targets and path geometry.

SI units throughout; nothing here reads program text.
"""
