"""The native (C++) twins of the four FMUs: build scripts (``python -m native.build``,
``python -m native.cross``, ``python -m native.build_options``) and their C++ sources
(native/README.md)."""
