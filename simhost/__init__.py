"""The simhost process: the shared MuJoCo world (see docs/architecture.md)."""
