"""Tooling around the controller: the command line (:mod:`wbc.tools.cli`), the
benchmark (:mod:`wbc.tools.bench`, with its :mod:`~wbc.tools.timing`,
:mod:`~wbc.tools.cliffs` and :mod:`~wbc.tools.peers` rows), the controller
comparison (:mod:`wbc.tools.compare`) and pictures (:mod:`wbc.tools.render`).

Nothing in the control core imports this package: a robot's loop needs
none of it.
"""
