"""The leader robot process: thin wiring over common/ (see docs/architecture.md)."""
