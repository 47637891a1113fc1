"""The run's topology, declared once (deploy/topology.py): the compose files are its output."""

from __future__ import annotations

from deploy.topology import RunSpec, compose_tls_yaml, compose_yaml, processes

from .conftest import ROOT


def test_the_compose_files_are_the_topologys_output() -> None:
    """deploy/compose.yaml and compose.tls.yaml are what `tandem topology --compose [--tls]`
    prints (regenerate them with it when the topology changes)."""
    assert (ROOT / "deploy" / "compose.yaml").read_text() == compose_yaml()
    assert (ROOT / "deploy" / "compose.tls.yaml").read_text() == compose_tls_yaml()


def test_every_process_of_a_run_gets_the_run_key() -> None:
    """With a key file each process but the router is given it; without, none is (they read
    $TANDEM_RUN_KEY, as the compose file sets it)."""
    spec = RunSpec(scenario="s.toml", run="r", endpoint="tcp/127.0.0.1:1", router=True)
    keyed = processes(RunSpec(**{**spec.__dict__, "key_file": "k"}))
    for process in keyed:
        assert ("--key" in process.args) == (process.name != "router"), process.name
    assert all("--key" not in p.args for p in processes(spec))
    assert "TANDEM_RUN_KEY" in compose_yaml()
