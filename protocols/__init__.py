"""The laboratory's procedure: plans, the plan runner, console, CLI, recording, analysis."""
