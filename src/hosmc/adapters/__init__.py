"""Adapters to the tools users already have: Gymnasium (:mod:`hosmc.adapters.gym`) and python-control
(:mod:`hosmc.adapters.control`). Each is an optional extra (``pip install hosmc[gym]``,
``hosmc[control]``) and adds no physics of its own: both advance the plant through the simulator's loop.
"""
