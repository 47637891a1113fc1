"""Deployment: the `tandem` command, launchers and (later) Zenoh configs and containers."""
