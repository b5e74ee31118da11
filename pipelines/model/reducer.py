"""One reducer of any kind, as the views and jobs that hold one reducer ask it things (issue 19).

A reducer is one disk with the ideal output or an assembly (N disks, output pins), each disk
parametric or traced. The layers above used to test which of these they held (``assembly is None``,
``profile is not None``) before every call; :class:`Reducer` is the one place that knows, and the
consumers ask it: its curves (:meth:`analyze`), its maxima over every angle (:meth:`suprema`), what
sets them (:meth:`limits`), its disks (:meth:`disk_geometries`), its profile model, its summary.
Built by :meth:`Reducer.of` from what the lake or a case file holds.
"""
from __future__ import annotations

from dataclasses import dataclass

from engine.geometry import ReducerGeometry


@dataclass(frozen=True)
class Reducer:
    """``geometry``: disk 1 on the pin ring (the thesis view; an assembly's disk 1); ``assembly``: the
    engine's AssemblyGeometry of N disks / output pins, or None (one disk, ideal output); ``profiles``:
    per disk its MeasuredProfile or None (parametric); ``disk_teeth``: per traced disk (1-based) its trace
    (nc arrays of points, mm), as the lake or the case file gives it."""

    geometry: ReducerGeometry
    assembly: object = None
    profiles: tuple = (None,)
    disk_teeth: dict | None = None

    @classmethod
    def of(cls, geometry: ReducerGeometry, assembly=None, profiles=None, disk_teeth: dict | None = None) -> "Reducer":
        """The reducer of ``geometry`` (disk 1), ``assembly`` (None: one disk) and ``profiles`` (a
        MeasuredProfile or None for one disk; a sequence per disk, or None, for an assembly); ``disk_teeth``:
        disk (1-based) -> its trace, a parametric disk's None left out."""
        disks = 1 if assembly is None else int(assembly.disks)
        if isinstance(profiles, (list, tuple)):
            profiles = tuple(profiles)
        else:
            profiles = (profiles,) + (None,) * (disks - 1)
        if len(profiles) != disks:
            raise ValueError(f"profiles: one per disk ({disks}), got {len(profiles)}")
        return cls(geometry, assembly, profiles, {d: t for d, t in (disk_teeth or {}).items() if t is not None})

    # -- what it is ------------------------------------------------------------------------------
    @property
    def is_one_disk(self) -> bool:
        """One disk with the ideal output (the thesis's reducer), the engine's single-disk model."""
        return self.assembly is None  # the one test of the kind; every method below asks this

    @property
    def disks(self) -> int:
        return len(self.profiles)

    @property
    def is_traced(self) -> bool:
        """Some disk has a measured trace as its profile."""
        return any(p is not None for p in self.profiles)

    @property
    def profile_model(self) -> str:
        """``"measured"`` when some disk is traced, else ``"parametric"`` (the PROFILE_MODELS names)."""
        return "measured" if self.is_traced else "parametric"

    @property
    def model(self) -> dict:
        """The reducer as the engine's functions take it: ``geometry`` and ``profile`` for the one disk
        with the ideal output, ``assembly`` and per-disk ``profiles`` otherwise."""
        if self.is_one_disk:
            return {"geometry": self.geometry, "profile": self.profiles[0]}
        return {"assembly": self.assembly, "profiles": self.profiles}

    # -- what it does ----------------------------------------------------------------------------
    def analyze(self, input_deg, solver: str = "exact"):
        """Curves at ``input_deg``: :func:`engine.analysis.analyze` of the one disk, or
        :func:`engine.assembly.analyze_assembly` (an AssemblyAnalysis) of the assembly, on their profiles."""
        if self.is_one_disk:
            from engine.analysis import analyze

            return analyze(self.geometry, input_deg, solver, profile=self.profiles[0])
        from engine.assembly import analyze_assembly

        return analyze_assembly(self.assembly, input_deg, solver, profiles=self.profiles)

    def suprema(self, start_deg: float, stop_deg: float, step_deg: float = 1.0, solver: str = "exact") -> dict:
        """Maxima over the continuous input angle (:func:`engine.suprema.reducer_suprema`)."""
        from engine.suprema import reducer_suprema

        return reducer_suprema(start_deg, stop_deg, step_deg=step_deg, solver=solver, **self.model)

    def limits(self, analysis) -> dict | None:
        """Which disk, ring pin and output pin set max KE / max backlash
        (:func:`pipelines.model.assembly_limits.limits`); None for one disk (its ring pin is in the curves)."""
        if self.is_one_disk:
            return None
        from .assembly_limits import limits

        return limits(self.assembly, analysis)

    def summary(self, limits: dict | None = None) -> dict | None:
        """The story's ``assembly`` block (disks, output pins, what sets the maxima), None for one disk."""
        if self.is_one_disk:
            return None
        return {"disks": self.assembly.disks, "nw": self.assembly.nw, "limits": limits}

    @staticmethod
    def assembly_analysis(analysis):
        """``analysis`` when it is an assembly's (an AssemblyAnalysis: disks' curves, states, binding),
        None for the one disk's (:meth:`analyze` gives either)."""
        from engine.assembly import AssemblyAnalysis

        return analysis if isinstance(analysis, AssemblyAnalysis) else None

    @staticmethod
    def summary_lines(summary: dict | None) -> list[str]:
        """What a person reads of :meth:`summary` (the assembly's disks, output and what sets the
        maxima); [] for one disk."""
        if summary is None:
            return []
        from .assembly_limits import limits_text

        output = f", {summary['nw']} output pins" if summary["nw"] else ", ideal output"
        return [f"  assembly of {summary['disks']} disks{output}; set by: {limits_text(summary['limits'])}"]

    @staticmethod
    def summary_json(summary: dict | None) -> dict:
        """The JSON keys of :meth:`summary`: ``{"assembly": ...}``, {} for one disk."""
        return {} if summary is None else {"assembly": summary}

    @staticmethod
    def trace_note(profile_model: str) -> str:
        """``", on the disk's measured trace"`` for a traced reducer (its :attr:`profile_model`), else ""."""
        return ", on the disk's measured trace" if profile_model == "measured" else ""

    def disk_geometries(self) -> list[ReducerGeometry]:
        """Each disk on the pin ring as a one-disk geometry (disk 1 first)."""
        if self.is_one_disk:
            return [self.geometry]
        from .assembly_errors import disk_geometry

        return [disk_geometry(self.assembly, d) for d in range(self.assembly.disks)]

    def trace_of(self, disk: int):
        """The trace of ``disk`` (1-based) as given (nc arrays of points), None when it is parametric."""
        return (self.disk_teeth or {}).get(disk)

    def case_disk_errors(self, case: dict) -> list[dict]:
        """Each disk's errors block in ``case`` (a case file's dict): the top-level ``errors`` of the one
        disk, else ``errors.disk[d]`` (docs/assemblies.md)."""
        return [case["errors"]] if self.is_one_disk else case["errors"]["disk"]

    def case_profiles(self) -> dict:
        """The case file's keys of the traced disks' traces: ``profile.teeth`` of the one disk, ``profiles``
        (per disk, null when parametric) of an assembly; {} when no disk is traced."""
        teeth = [None if self.trace_of(d) is None else {"teeth": [t.tolist() for t in self.trace_of(d)]}
                 for d in range(1, self.disks + 1)]
        if not any(teeth):
            return {}
        return {"profile": teeth[0]} if self.is_one_disk else {"profiles": teeth}

