"""The follower robot process: thin wiring over common/ (see docs/architecture.md)."""
