"""Tandem's shared library: control math, protocol, transport, robot model. No process code."""
