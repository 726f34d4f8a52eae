"""Outputs: figures, summary.json, CSVs, report.md, and the analyze CLI."""
