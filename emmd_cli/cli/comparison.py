"""What ``emmd compare`` gives back: every method's scores, the task, the paths and the problem."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Comparison:
    """Every method's scores (or ``{"skipped": reason}``) by name, the shared task, each method's paths
    (A, T, d) and the built problem (for previews)."""

    methods: dict
    task: dict
    paths: dict
    problem: object

    def as_dict(self) -> dict:
        """``{"methods": ..., "task": ...}``, what ``emmd compare --json`` prints."""
        return {"methods": self.methods, "task": self.task}

    def table(self) -> list[str]:
        """The methods as text rows (seen shares for camera tasks), a header first."""
        camera = self.problem.robot != "point"
        rows = [f"{'method':16s} {'seen':>6s} {'seen-unoccl':>11s} {'mmd2':>10s} {'length':>10s} {'feasible':>8s} "
                f"{'seconds':>8s}" if camera else
                f"{'method':16s} {'mmd2':>10s} {'coverage':>9s} {'length':>10s} {'spectral':>11s} {'seconds':>8s}"]
        for name, m in self.methods.items():
            if "skipped" in m:
                rows.append(f"{name:16s} skipped: {m['skipped']}")
            elif camera:
                rows.append(f"{name:16s} {m['seen_area_share']:6.3f} {m['seen_area_share_unoccluded']:11.3f} "
                            f"{m['mmd2']:10.4g} {m['length']:10.4g} {str(m['feasible']):>8s} {m['seconds']:8.2f}")
            else:
                spec_v = "-" if m["spectral"] is None else f"{m['spectral']:.4g}"
                rows.append(f"{name:16s} {m['mmd2']:10.4g} {m['coverage']:9.3f} {m['length']:10.4g} {spec_v:>11s} "
                            f"{m['seconds']:8.2f}")
        return rows
