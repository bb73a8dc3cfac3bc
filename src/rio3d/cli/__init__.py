"""The ``rio3d`` command line: one thin function per command over the library's API."""
