"""The ``rehabkit`` command line: one sub-command group per mechanism."""
