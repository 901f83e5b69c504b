"""The specimen side of the bench: materials, the SPH solver and reduced specimen models.

Imports nothing from `rig`, `controllers` or `protocols` (see DESIGN.md: dependencies
point one way)."""
