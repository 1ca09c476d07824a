"""Beacon placement and inference for RF localization (thesis chapter 2) as a coopt plugin.

The allocation of beacons to candidate locations and channels is learned jointly with a neural
localization network, through a differentiable model of RF propagation (eq. 2.4-2.5).
"""

__version__ = "0.1.0"
