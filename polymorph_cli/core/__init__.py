"""Numerical core: numpy (and scipy) only; no click, no SVG libraries, no file I/O."""
