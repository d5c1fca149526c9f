"""The peer of ``bench_measured.py``: impedance.py's best constant-phase-element circuit.

Run by the benchmark inside a scratch virtual environment with ``impedance`` installed (it is
not a dependency of fracmon_ros).  For each CSV file ``frequency_hz,real,imag`` given on the
command line it fits ``R0-p(R1,CPE1)`` and ``R0-p(R1,CPE1)-p(R2,CPE2)`` with
``impedance.models.circuits.CustomCircuit`` from several starting guesses (CPE exponents 0.6,
0.8, 0.95; corner frequency at, above and below the peak of −Im Z; for two CPEs three splits of
the resistance, the two corners a decade either side) and both of its weightings (plain and by
modulus), and keeps for each circuit the fit of lowest relative RMS complex error
``√(mean |Z_fit − Z|² / |Z|²)``.  Prints one JSON line per file as it is done: the file and, per
circuit, the error, the parameters and the CPU seconds of all its starts.
"""

from __future__ import annotations

import json
import sys
import time
import warnings

import numpy as np

CIRCUITS = {"R0-p(R1,CPE1)": 1, "R0-p(R1,CPE1)-p(R2,CPE2)": 2}


def relative_rms(model: np.ndarray, data: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.abs(model - data) ** 2 / np.abs(data) ** 2)))


def guesses(f: np.ndarray, z: np.ndarray, elements: int) -> list[list[float]]:
    # impedance.py bounds every resistance below by 0: a spectrum whose real part dips below
    # zero at the top of the band (an inductive or noisy line) would otherwise start outside
    # the bounds and every fit would be refused.
    r0 = max(float(np.min(z.real)), 1e-6 * float(np.max(np.abs(z))))
    rt = max(float(np.max(z.real)) - r0, 1e-9 * abs(r0) + 1e-12)
    peak = float(f[np.argmin(z.imag)])
    out = []
    for n in (0.6, 0.8, 0.95):
        for fc in (peak, peak * 10, peak / 10):
            if elements == 1:
                out.append([r0, rt, 1 / (rt * (2 * np.pi * fc) ** n), n])
                continue
            for split in (0.5, 0.2, 0.8):
                r1, r2 = rt * split, rt * (1 - split)
                out.append([r0, r1, 1 / (r1 * (2 * np.pi * fc * 10) ** n), n,
                            r2, 1 / (r2 * (2 * np.pi * fc / 10) ** n), n])
    return out


def best_circuit(f: np.ndarray, z: np.ndarray) -> dict[str, dict]:
    from impedance.models.circuits import CustomCircuit

    result = {}
    for circuit, elements in CIRCUITS.items():
        start = time.process_time()
        best = (np.inf, None)
        for guess in guesses(f, z, elements):
            for by_modulus in (False, True):
                try:
                    fitted = CustomCircuit(circuit, initial_guess=guess)
                    fitted.fit(f, z, weight_by_modulus=by_modulus)
                    err = relative_rms(fitted.predict(f), z)
                except (RuntimeError, ValueError, np.linalg.LinAlgError):
                    continue
                if err < best[0]:
                    best = (err, [float(p) for p in fitted.parameters_])
        result[circuit] = {"rel_rms": best[0], "parameters": best[1],
                           "cpu_s": time.process_time() - start}
    return result


def main(paths: list[str]) -> None:
    warnings.filterwarnings("ignore")
    for path in paths:
        data = np.loadtxt(path, delimiter=",", skiprows=1)
        fits = best_circuit(data[:, 0], data[:, 1] + 1j * data[:, 2])
        print(json.dumps({"file": path, "circuits": fits}), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
