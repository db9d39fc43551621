"""Benchmarks behind `drlplan bench NAME`: each writes machine-readable results and a Markdown table."""
