"""quadsmc: a lab for robust control of quadrotor UAVs.

The core is the adaptive sliding mode controller (ASMC) of Husen's MSc thesis
(Adama Science and Technology University, 2023); equation numbers such as
(3.32) in the code refer to that thesis.
"""

__version__ = "0.1.0"
