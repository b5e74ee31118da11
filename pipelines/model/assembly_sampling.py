"""Monte Carlo assemblies with common random numbers: the errors of ``engine.errors.ASSEMBLY_ERRORS``.

Each error reads its own stream, keyed as in :mod:`pipelines.model.sampling` by (seed, stream id) for disk 1,
and by (seed, stream id, d) for disk d ≥ 2 (per-disk and per-hole errors): so sample i's disk 1 is
drawn exactly as the single-disk sampler draws sample i (a two-disk reducer differs from the one-disk
one by its second disk only), and any sample range gives the same numbers. Per-pin errors take np
values, output pin errors nw, per disk one value, per hole nw values of each disk.
"""
from __future__ import annotations

import numpy as np
from scipy.special import ndtri

from engine.assembly import AssemblyGeometry, OutputDesign
from engine.assembly_batch import build_assemblies
from engine.errors import ASSEMBLY_ERRORS, Registry
from engine.geometry import Design, Modification

from .sampling import _uniform


def _stream(seed: int, stream_id: int, disk: int, start: int, count: int, width: int) -> np.ndarray:
    if disk == 0:
        return _uniform(seed, stream_id, start, count, width)
    bitgen = np.random.PCG64(np.random.SeedSequence([int(seed), stream_id, disk]))
    bitgen.advance(int(start) * width)
    return np.random.Generator(bitgen).random((count, width)) + 2.0**-54


def assembly_standard_draws(seed: int, start: int, count: int, np_: int, disks: int, nw: int = 0,
                            registry: Registry = ASSEMBLY_ERRORS) -> dict[str, np.ndarray]:
    """Standard draws (normal; uniform in (0, 1) for angles) of samples start..start+count−1: per-pin
    (count, np), per disk (count, N), output pin (count, nw), hole (count, N, nw); output-mechanism
    errors only when ``nw`` > 0."""
    if seed < 0:
        raise ValueError(f"seed: must be >= 0, got {seed}")
    out = {}
    for name, spec in registry.items():
        if spec.of_output and nw == 0:
            continue
        if spec.scope in ("disk", "hole"):
            width = 1 if spec.scope == "disk" else nw
            u = np.stack([_stream(seed, spec.stream_id, d, start, count, width) for d in range(disks)], axis=1)
            u = u[:, :, 0] if spec.scope == "disk" else u
        elif spec.scope == "output_pin":
            u = _stream(seed, spec.stream_id, 0, start, count, nw)
        elif spec.per_pin:
            u = _stream(seed, spec.stream_id, 0, start, count, np_)
        else:
            u = _stream(seed, spec.stream_id, 0, start, count, 1)[:, 0]
        out[name] = u if spec.law == "uniform_angle" else ndtri(u)
    return out


def sample_assemblies(design: Design, modification: Modification, disks: int, output: OutputDesign | None,
                      zones: dict, seed: int, start: int = 0, count: int = 1000,
                      registry: Registry = ASSEMBLY_ERRORS) -> AssemblyGeometry:
    """Geometry of Monte Carlo assemblies start..start+count−1; ``zones``: tolerance zone per error
    name in the error's unit (σ = TZ/6; absent: the registry default)."""
    unknown = set(zones) - set(registry.zone_names)
    if unknown:
        raise ValueError(f"zones: unknown error {sorted(unknown)[0]!r} (known: {', '.join(registry.zone_names)})")
    nw = 0 if output is None else int(output.nw)
    draws = assembly_standard_draws(seed, start, count, design.np, disks, nw, registry)
    errors = {name: registry[name].scale(d, zones.get(name, registry[name].default_zone_mm))
              for name, d in draws.items()}
    return build_assemblies(design, modification, disks, output, errors, n=count)
