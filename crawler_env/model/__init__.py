"""The robot as MuJoCo sees it: parameters (``params``), the MJCF builder (``builder``),
element names (``consts``), physics accessors of ``(model, data)`` (``physics``), support
holding experiments (``holding``), scenes with walls (``scenes``) and plants that differ from
the model (``mismatch``)."""
