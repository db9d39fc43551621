"""File formats for results: plans as JSON and CSV."""
