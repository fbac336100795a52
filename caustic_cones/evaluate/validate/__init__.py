"""`validate`: the fitted predictions against the ground truth (``run``: the verb; ``compute``, ``figures``, ``report``
its stages; ``departed``, ``near_field``, ``eevee_windows``, ``fill_grid_check``, ``vessels``: the reports beside it)."""
