"""The sliding-mode family: the thesis's ASMC, classical SMC and the
physical-flight ASMC share one law (:mod:`.law`, as stages) and one layout
(:mod:`.layout`); they differ in their parameter models (:mod:`.config`)."""

from ..base import ControllerSpec
from .config import (ClaimsASMC, ClassicalSMC, DobASMC, PhysicalASMC, SlidingModeParams,
                     ThesisASMC, pack_claims, pack_sliding_mode)
from .layout import INFO, INFO_DHAT, PARAMS, STATE
from .law import sliding_mode_step
from .takeoff import TAKEOFF_INFO, TAKEOFF_PARAMS, TAKEOFF_STATE, takeoff_step


def _spec(name: str, description: str, model, tunable, presets, **extra) -> ControllerSpec:
    return ControllerSpec(name=name, description=description, params_model=model,
                          params=extra.pop("params", PARAMS), state=extra.pop("state", STATE),
                          info=extra.pop("info", INFO), pack=extra.pop("pack", pack_sliding_mode),
                          step=extra.pop("step", sliding_mode_step), tunable=tunable,
                          presets=presets, **extra)


ASMC = _spec("asmc", "the thesis's adaptive sliding mode controller (ch. 4, Appendix B)",
             ThesisASMC, ("lam", "beta"),
             {"gains": "thesis-table-5.2 (Table 5.2)"})
SMC = _spec("smc", "classical sliding mode control, fixed switching gain K (4.8)",
            ClassicalSMC, ("lam", "K"), {"gains": "thesis-table-5.2 (Table 5.2)"})
ASMC_PHYSICAL = _spec("asmc-physical",
                      "the physical-flight ASMC: mass adaptation, lift-off identification, "
                      "anti-windup, thrust-limited tilt (docs/physical-asmc.md)",
                      PhysicalASMC, ("lam", "kp", "ki", "beta"),
                      {"gains": "physical-asmc", "options": "physical"})

DOB_ASMC = _spec("dob-asmc",
                 "the physical-flight ASMC with the disturbance observer's estimate in its "
                 "equivalent control (docs/controllers.md)",
                 DobASMC, ("lam", "kp", "ki", "beta"),
                 {"gains": "dob-asmc (physical-asmc, ki = 0 on phi, theta, psi, z)",
                  "options": "physical"},
                 info=INFO_DHAT, estimator="dob")
#: the claims configuration's observer (docs/claims-config.md): rates [rad/s]
#: and the rotors' reaction torque in its yaw model
CLAIMS_DOB = {"wn": {"phi": 47.0782, "theta": 47.0782, "psi": 34.7895, "z": 47.0782},
              "reaction": True}
ASMC_CLAIMS = _spec("asmc-claims",
                    "the claims configuration: a time-optimal take-off, then dob-asmc with "
                    "per-channel prefilters, a yaw command shaped for the reaction torque, an "
                    "observer that models it (docs/claims-config.md)",
                    ClaimsASMC, ("lam", "kp", "ki", "beta"),
                    {"gains": "claims", "options": "claims", "takeoff": "on (control/smc/takeoff.py)",
                     "estimator": "dob, wn = 47 (yaw 35), reaction torque modelled"},
                    params=TAKEOFF_PARAMS, state=TAKEOFF_STATE, info=TAKEOFF_INFO,
                    pack=pack_claims, step=takeoff_step, estimator="dob",
                    estimator_defaults=CLAIMS_DOB)

__all__ = ["ASMC", "SMC", "ASMC_PHYSICAL", "ASMC_CLAIMS", "DOB_ASMC", "SlidingModeParams"]
