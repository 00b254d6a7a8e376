"""airground_formation: formation control of a quadrotor and two unicycles.

The ROS-free library of the package: models (1)-(5), the formation error
system (6)-(16), the LMI gain synthesis (17)-(25) and (36), artificial
potential fields (26)-(28) and the settling time (33) of the paper in
``shared/paper``. Nodes under ``nodes/`` are thin ROS shells over it.
"""

__version__ = "0.1.0"
