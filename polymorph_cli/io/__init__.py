"""Readers and writers: the only place that touches files and file formats."""
