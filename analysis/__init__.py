"""Reports and figures from results folders; reads results files only, never simulates."""

__all__: list[str] = []
