"""`bench`: speed against error of every way to light the floor (``run``: the verb and its measurements;
``report``: its tables and plots; ``anyfill``: the rows at fills no capture saw)."""
