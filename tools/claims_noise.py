"""The claims figures of ``asmc-claims`` with the physical-noise sensor model.

    python tools/claims_noise.py

Flies claims-nominal, claims-wind and claims-mass with claims-noise's sensor
(IMU 0.002 rad, gyro 0.01 rad/s, motion capture 1 mm / 0.01 m/s, 2 ms delay)
and judges them with the claims code of ``quadsmc reproduce`` (column
physical-claims; C9-C11 against the noise-free retuned SMC, C12 the open
loop).  The figures are in docs/claims-config.md.
"""
from quadsmc.scenarios import load, simulate
from quadsmc.studies import claims as cl
from quadsmc.studies.reproduce import CLAIMS_CFG, CLAIMS_SCENARIOS, claim_view

NOISE = ["sensor.noise=[0.002, 0.01, 0.001, 0.01]", "sensor.delay=1"]


def main() -> None:
    results = {}
    for scen in CLAIMS_SCENARIOS.values():
        sets = NOISE if scen.startswith("claims-") else None
        results.setdefault(scen, {})["physical"] = simulate(load(scen, sets=sets))
    for inp in ("roll", "pitch", "yaw", "throttle"):
        s = f"thesis-openloop-{inp}"
        results[s] = {"physical": simulate(load(s, mode="physical"))}
    for r in cl.evaluate_claims(claim_view(results), modes=(CLAIMS_CFG,)):
        m = r["modes"][CLAIMS_CFG]
        print(f"{r['id']}: {m['verdict']} | {m['value']}")


if __name__ == "__main__":
    main()
