"""Reports a run or a sweep leaves: the terminal table, report.md, the paper's figures."""
