"""collisio.report: figures (matplotlib) and the self-contained HTML report.

Import the submodules (:mod:`collisio.report.plots`, :mod:`collisio.report.html`,
:mod:`collisio.report.paper`) directly; nothing heavy is imported here.
"""
