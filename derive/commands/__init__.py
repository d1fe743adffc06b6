"""The user-facing commands, built on :mod:`derive.pipeline`: the ``derive``
command line (:mod:`.cli`), the seed's op-count tables (:mod:`.tables`), IK
accuracy (:mod:`.accuracy`), timings (:mod:`.bench`), the seed's simulations
(:mod:`.simulate`) and drawings of IK solutions (:mod:`.draw`), with what they
share: the argument parser and robot arguments (:mod:`.args`) and an
independent float FK with 3-D plotting helpers (:mod:`.arm3d`).  Nothing
outside this package imports it."""
