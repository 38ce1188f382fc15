"""Core numerics: geometry, follower models, leader motions, the batched simulator.

Nothing here imports gymnasium or pettingzoo; arrays in, arrays out.
"""
