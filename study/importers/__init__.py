"""Importers: data recorded elsewhere, written into a normal study store with its provenance."""
