"""`tandem suite`: the scenario suite's runner, its thresholds and its verdict."""
