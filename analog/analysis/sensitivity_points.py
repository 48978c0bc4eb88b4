"""The outputs of ``analog analyze sensitivity`` by name, each with the operating point the paper
gives it (used where the command line leaves the model, Q_in or rho open).

A module of its own, with no imports, so the command line's parser lists the outputs and their
points (``--output`` choices and help) without loading the analysis (numpy, scipy); the
analysis (``sensitivity_outputs.OUTPUTS``) takes its points from here, one output for each name.
Keys of a point: ``model`` (preset name), ``q_in_slpm`` (SLPM), ``rho`` (0..1).
"""

OUTPUT_POINTS: dict[str, dict] = {
    "b_min": {"model": "initial", "q_in_slpm": 15.0},
    "psi_cusp": {"model": "initial"},
    "psi_cusp_refit": {"model": "initial"},
    "q_plus": {"model": "initial"},
    "q_minus": {"model": "initial"},
    "q_reg_minus": {"model": "modified", "rho": 1.0},
    "lpc": {"model": "modified", "q_in_slpm": 15.0},
    "period": {"model": "modified", "q_in_slpm": 15.0},
    "dp_regulation": {"model": "modified", "q_in_slpm": 15.0},
}
