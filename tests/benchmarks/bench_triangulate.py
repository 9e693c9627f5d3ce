"""Throughput and accuracy of ringcap's Eq. 1 kernel against aniposelib on identical input (prints figures).

Run: ``PYTHONPATH=src .venv/bin/python tests/benchmarks/bench_triangulate.py [--points 100000] [--repeats 5]``.
Single-threaded BLAS (OMP/OPENBLAS/XLA threads 1) so both sides run on one core.

Two comparisons, each the median of ``--repeats`` timed runs after a warm-up (aniposelib's JAX jit compile):
- kernel: ``triangulate_weighted(P, xy_px, w)`` vs ``jax.vmap(jax.jit(aniposelib.cameras.triangulate_simple))``
  fed the same undistorted pixels and the same (C, 3, 4) pixel projection matrices;
- end to end: ``rig.undistort_points`` + kernel vs ``aniposelib.cameras.CameraGroup.triangulate(undistort=True)``
  on the same distorted pixels.
Accuracy: median / 95th-percentile 3D error vs ground truth on a noisy set where each view's pixel noise σ grows as
its confidence falls (σ = 1 px + 12 px·(1 − c)), so Eq. 1's weights have something to use.
"""

from __future__ import annotations

import argparse
import os
import time

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")

import numpy as np  # noqa: E402

from ringcap.cameras import Camera, Rig  # noqa: E402
from ringcap.triangulate.dlt import triangulate_weighted  # noqa: E402


def look_at(name: str, eye: np.ndarray, target: np.ndarray, f_px: float, dist: tuple[float, ...]) -> Camera:
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    R = np.stack([x, np.cross(z, x), z])
    K = np.array([[f_px, 0, 959.5], [0, f_px, 539.5], [0, 0, 1]])
    return Camera(name, K, np.array(dist), R, -R @ eye, (1920, 1080))


def ring_rig(n_cams: int = 5) -> Rig:
    angles = 2 * np.pi * np.arange(n_cams) / n_cams
    return Rig(tuple(look_at(f"cam{i}", np.array([6 * np.cos(a), 6 * np.sin(a), 2.5]), np.array([0, 0, 1.0]),
                             1100 + 60 * i, (-0.12, 0.03, 0.0005, -0.0003, 0.0)) for i, a in enumerate(angles)))


def median_time(fn, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    import aniposelib.cameras as ac
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    rng = np.random.default_rng(0)
    rig = ring_rig()
    n, n_cams = args.points, len(rig)
    P = rig.projection_matrices()
    truth = rng.uniform([-2.5, -2.5, 0.0], [2.5, 2.5, 2.0], (n, 3))
    ideal = np.moveaxis(rig.project(truth, distort=False), 0, 1)  # (N, C, 2) undistorted px
    conf = rng.uniform(0.2, 1.0, (n, n_cams))
    sigma_px = 1.0 + 12.0 * (1.0 - conf)
    noisy = ideal + rng.normal(size=ideal.shape) * sigma_px[..., None]
    print(f"{n} points, {n_cams} cameras, 1920x1080, f 1100-1340 px, noise sigma 1-13 px by confidence")

    # --- kernel vs triangulate_simple, same undistorted pixels and pixel P ----------------------------------------
    vtri = jax.vmap(jax.jit(ac.triangulate_simple), in_axes=(1, None, 1))
    pts_cn = np.ascontiguousarray(np.moveaxis(noisy, 1, 0))  # (C, N, 2) as aniposelib wants
    P_j = jnp.asarray(P)

    def run_anipose() -> np.ndarray:
        pts = jnp.asarray(pts_cn)
        return np.asarray(vtri(pts, P_j, ~jnp.isnan(pts[:, :, 0])))

    run_anipose()  # jit warm-up
    triangulate_weighted(P, noisy[:1000], conf[:1000])
    t_ani, out_ani = median_time(run_anipose, args.repeats)
    t_ours, out_ours = median_time(lambda: triangulate_weighted(P, noisy, conf), args.repeats)
    t_ours_u, out_ours_u = median_time(lambda: triangulate_weighted(P, noisy, None), args.repeats)
    print("\nkernel (undistorted px in, points out), median of", args.repeats)
    print(f"  aniposelib triangulate_simple (jax vmap+jit) : {n / t_ani:12.3e} points/s")
    for label, t in (("weights   ", t_ours), ("unweighted", t_ours_u)):
        print(f"  ringcap triangulate_weighted, {label}   : {n / t:12.3e} points/s  ratio {t_ani / t:.1f}x")

    def err_stats(est: np.ndarray) -> str:
        e = np.linalg.norm(est - truth, axis=1) * 1000
        return f"median {np.nanmedian(e):6.2f} mm, p95 {np.nanpercentile(e, 95):6.2f} mm"

    print("\naccuracy vs ground truth (same noisy input)")
    print(f"  aniposelib triangulate_simple (unweighted)   : {err_stats(out_ani)}")
    print(f"  ringcap, unweighted                          : {err_stats(out_ours_u)}")
    print(f"  ringcap, Eq. 1 confidence weights            : {err_stats(out_ours)}")
    print(f"  max |ringcap unweighted - aniposelib|        : {np.nanmax(np.abs(out_ours_u - out_ani)) * 1e3:.2e} mm")

    # --- end to end from distorted pixels --------------------------------------------------------------------------
    # Lens-distorted pixels of the truth with the same noise draw (noise added after distortion).
    noise = noisy - ideal
    dist_px = rig.project(truth) + np.moveaxis(noise, 1, 0)  # (C, N, 2)
    group = ac.CameraGroup([ac.Camera(name=c.name, size=c.image_size, matrix=c.K, dist=c.dist, rvec=c.rvec, tvec=c.t)
                            for c in rig])
    group.triangulate(dist_px[:, :1000].copy(), undistort=True)  # jit warm-up
    t_grp, out_grp = median_time(lambda: group.triangulate(dist_px, undistort=True), args.repeats)

    def ours_e2e() -> np.ndarray:
        return triangulate_weighted(P, np.moveaxis(rig.undistort_points(dist_px), 0, 1), conf)

    t_e2e, out_e2e = median_time(ours_e2e, args.repeats)
    print("\nend to end (distorted px in, undistort + triangulate), median of", args.repeats)
    print(f"  aniposelib CameraGroup.triangulate           : {n / t_grp:12.3e} points/s  {err_stats(out_grp)}")
    print(f"  ringcap undistort_points + weighted kernel   : {n / t_e2e:12.3e} points/s  {err_stats(out_e2e)}"
          f"  ratio {t_grp / t_e2e:.1f}x")


if __name__ == "__main__":
    main()
