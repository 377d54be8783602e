"""Studies and reports that read results (or run small validation batches) and print figures."""

__all__: list[str] = []
