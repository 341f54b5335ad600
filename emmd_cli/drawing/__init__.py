"""Drawings of plans: the scene a plan makes (:mod:`.scene`), PNG/PDF/SVG and GLB files (:mod:`.render`),
and the offline interactive HTML page (:mod:`.render_web`). The suffixes each writes are here, so a command
can check an output path without importing matplotlib or trimesh."""

PREVIEW_SUFFIXES = (".png", ".pdf", ".svg", ".jpg")  # pictures (matplotlib)
WEB_SUFFIXES = (".html", ".glb")                      # the offline page, the 3-D scene (trimesh)
RENDER_SUFFIXES = PREVIEW_SUFFIXES + WEB_SUFFIXES     # what emmd render and plan --preview write
