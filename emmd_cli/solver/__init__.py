"""The solver chain: NCG (:mod:`.ncg`), the augmented Lagrangian around it (:mod:`.lagrangian`), stages and
the final projection (:mod:`.optimize`, :mod:`.projection`), several starts (:mod:`.restarts`), feasibility
restoration (:mod:`.restoration`) and the exact verdict (:mod:`.verdict`), with one settings type
(:mod:`.settings`). No module here imports a pipeline."""
