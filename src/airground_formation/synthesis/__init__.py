"""Gain synthesis: the LMI min-max problem (25) / (36) and gain configs and files.

* :mod:`.gains`     gains configs (weights, model), the controller gains and gains files
* :mod:`.problem`   the synthesis problem: cost (19)-(23), the LMI (25) / (36) and the
  constraints of the selection rules (:class:`.problem.SynthesisProblem`)
* :mod:`.lmi`       the certified selection rule of the paper's PD law, gain evaluation
* :mod:`.integral`  the same rule with integral action for the drone (augmented system)
* :mod:`.delay`     input delay: the augmented model, delay margins, and the same rule with
  gains certified for a delay varying in [0, D] (``gains --delay-steps D``)

Each imports only those listed before it (no import cycle: test/unit/test_import_cycles.py).

Imports rule: ``core``, ``errors``, ``validation``; NumPy, SciPy, cvxpy, PyYAML. Never
rospy, and nothing of the study, station, stub, analysis, ros or cli layers.
"""
