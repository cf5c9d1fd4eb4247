"""Erasure codes for the image stream's parity: encode and decode time per frame.

One frame as the SITL sends it at 0.48 m: k = 41 data chunks of 253 bytes; r parity chunks
(9 = 0.2 of the data, 21 = the default 0.5) and r data chunks lost, every code rebuilding the
same data. Candidates: the project's own Cauchy Reed-Solomon code in numpy
(core.camera.erasure_code, MIT, the one shipped), zfec (GPL-2+ / TGPPL, the former optional
extra), galois (MIT, numba-compiled GF(2^8) arrays: the same Cauchy code), reedsolo (MIT-0 /
public domain, pure Python: one RS codeword per byte column) and pyeclib (BSD,
liberasurecode_rs_vand). Those not installed are skipped, naming their pip command (they are
measurement candidates only, no extra of the project).

    python benchmarks/bench_fec_codes.py [--repeats 20]

Prints the median encode and decode milliseconds per frame and the import time.
"""

from __future__ import annotations

import argparse
import importlib
import time
from collections.abc import Callable

import numpy as np

from core.camera import erasure_code

K, L = 41, 253


def median_ms(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up (JIT, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def timed_import(name: str) -> tuple[object, float]:
    t0 = time.perf_counter()
    module = importlib.import_module(name)
    return module, time.perf_counter() - t0


Case = tuple[Callable[[], object], Callable[[], object]]  # (encode, decode)


def ours(data: np.ndarray, r: int, lost: list[int]) -> Case:
    parity = erasure_code.encode(data, r)
    blocks = {i: b for i, b in enumerate([*data, *parity]) if i not in lost}
    assert np.array_equal(erasure_code.recover(K, blocks), data)
    return (lambda: erasure_code.encode(data, r)), (lambda: erasure_code.recover(K, blocks))


def zfec_case(data: np.ndarray, r: int, lost: list[int]) -> Case:
    zfec = importlib.import_module("zfec")
    chunks = [bytes(d) for d in data]
    enc, dec = zfec.Encoder(K, K + r), zfec.Decoder(K, 256)
    parity = enc.encode(chunks, tuple(range(K, K + r)))
    blocks = {i: b for i, b in enumerate([*chunks, *parity]) if i not in lost}
    nums = tuple(sorted(blocks))[:K]
    assert list(dec.decode(tuple(blocks[n] for n in nums), nums)) == chunks
    return (
        lambda: enc.encode(chunks, tuple(range(K, K + r))),
        lambda: dec.decode(tuple(blocks[n] for n in nums), nums),
    )


def galois_case(data: np.ndarray, r: int, lost: list[int]) -> Case:
    gf = importlib.import_module("galois").GF(2**8)
    c = gf(erasure_code.cauchy(K, r))
    d = gf(data)
    parity = c @ d
    known = [j for j in range(K) if j not in lost]

    def decode() -> object:
        syndrome = parity[: len(lost)] - c[: len(lost), known] @ d[known]
        return np.linalg.solve(c[: len(lost), lost], syndrome)

    assert np.array_equal(np.asarray(decode()), data[lost])
    return (lambda: c @ d), decode


def reedsolo_case(data: np.ndarray, r: int, lost: list[int]) -> Case:
    rs = importlib.import_module("reedsolo").RSCodec(r, nsize=K + r)
    columns = [bytes(data[:, j]) for j in range(L)]
    words = [bytearray(rs.encode(c)) for c in columns]
    for w in words:
        for i in lost:
            w[i] = 0

    def decode() -> list[bytes]:
        return [bytes(rs.decode(w, erase_pos=lost)[0]) for w in words]

    assert decode() == columns
    return (lambda: [rs.encode(c) for c in columns]), decode


def pyeclib_case(data: np.ndarray, r: int, lost: list[int]) -> Case:
    driver = importlib.import_module("pyeclib.ec_iface").ECDriver(
        k=K, m=r, ec_type="liberasurecode_rs_vand"
    )
    blob = data.tobytes()
    kept = [f for i, f in enumerate(driver.encode(blob)) if i not in lost]
    assert driver.decode(kept) == blob
    return (lambda: driver.encode(blob)), (lambda: driver.decode(kept))


CANDIDATES = (  # label, module to import, pip package, case
    ("numpy Cauchy RS (core.camera.erasure_code, MIT; shipped)", "numpy", "numpy", ours),
    ("zfec (GPL-2+ / TGPPL)", "zfec", "zfec", zfec_case),
    ("galois Cauchy (MIT, numba)", "galois", "galois", galois_case),
    ("reedsolo, 253 codewords (MIT-0, pure Python)", "reedsolo", "reedsolo", reedsolo_case),
    ("pyeclib liberasurecode_rs_vand (BSD)", "pyeclib.ec_iface", "pyeclib", pyeclib_case),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args()
    data = np.random.default_rng(1).integers(0, 256, (K, L), dtype=np.uint8)
    print(f"k = {K} data chunks of {L} bytes; r parity chunks, r data chunks lost")
    print("| code | import [s] | r | encode [ms/frame] | decode [ms/frame] |")
    print("|---|---|---|---|---|")
    for label, module, package, case in CANDIDATES:
        try:
            _, import_s = timed_import(module)
        except ImportError:
            print(f"| {label} | not installed: pip install {package} | | | |")
            continue
        for r in (9, 21):
            lost = list(range(0, 2 * r, 2))  # every other chunk of the first 2r
            encode, decode = case(data, r, lost)
            reps = max(2, args.repeats // 10) if package == "reedsolo" else args.repeats
            enc_ms, dec_ms = median_ms(encode, reps), median_ms(decode, reps)
            print(f"| {label} | {import_s:.2f} | {r} | {enc_ms:.3f} | {dec_ms:.3f} |")


if __name__ == "__main__":
    main()
