"""Shared compiled geometry, the ground floor under ``sim``, ``metrics`` and ``viz``: the jit
options (``jit``), the cell list and its all-pairs reference (``neighbors``), counter-based
random numbers (``rngkernel``), the response curves of the flocking models (``shapes``) and
the array layouts of the controller protocol (``layout``)."""
