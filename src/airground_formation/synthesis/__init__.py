"""Gain synthesis: the LMI min-max problem (25) / (36) and gain configs and files.

* :mod:`.gains`  gains configs (weights, model), the controller gains and gains files
* :mod:`.lmi`    the LMI (25) / (36), the certified selection rule, gain evaluation

Imports rule: ``core``, ``errors``, ``validation``; NumPy, SciPy, cvxpy, PyYAML. Never
rospy, and nothing of the study, station, stub, analysis, ros or cli layers.
"""
