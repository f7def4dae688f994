"""The composition layer: what puts the roles together into a study. The command line
(:mod:`blockcopy.cli`), the batch study simulator (:mod:`blockcopy.simulate`), the auto-trained
model (:mod:`blockcopy.auto`) and the replay session (:mod:`blockcopy.replay`) sit here, above the
packages they compose (``game``, ``devices``, ``predictor``, ``recorder``), which import only
``runtime`` and never this."""
