"""Drawings of plans: the scene a plan makes (:mod:`.scene`), PNG/PDF/SVG and GLB files (:mod:`.render`),
and the offline interactive HTML page (:mod:`.render_web`)."""
