"""Deployment of the derived controller: the generated C library and its closed-loop check.

:mod:`fvsafc.deploy.tables` turns an experiment's loop controllers into the data of the C
library (:mod:`fvsafc.codegen.c_export`); :mod:`fvsafc.deploy.c_build` compiles it with the
system C compiler and loads it; :mod:`fvsafc.deploy.closed_loop` runs the simulator's plant
with the C controller in the loop; :mod:`fvsafc.deploy.check` compares that run with the
simulator's own, step by step, and times the C step.
"""
