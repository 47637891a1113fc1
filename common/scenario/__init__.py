"""Scenario files: the schema (`schema`), decoding with every problem named (`validate`), and
loading with `extends` into a `Scenario` (`load`)."""

from common.scenario.load import (
    LINKS,
    ControllerConfig,
    Scenario,
    build_scenario,
    link_config,
    load_scenario,
    parse_scenario,
    read_document,
)

__all__ = [
    "LINKS",
    "ControllerConfig",
    "Scenario",
    "build_scenario",
    "link_config",
    "load_scenario",
    "parse_scenario",
    "read_document",
]
