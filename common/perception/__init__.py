"""Seeing the stretcher: handle detectors behind one interface and monocular ranging."""
