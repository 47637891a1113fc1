"""Everything streams to Rerun: one recording per run, shared by every process."""
