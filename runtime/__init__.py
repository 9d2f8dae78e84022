"""Numerical runtime of vehicle-eom: load a model set, integrate it with IDAS, run studies.

Never imports SymPy: everything symbolic is done by vehicle_eom.derive. The public API is
the top-level package (``import vehicle_eom as ve``, runtime/api/); the rooms here are
integrate/ (the core), inputs/, studies/, reports/ and app/ (see the README's Layout).
"""
