"""`bench`: speed against error of every way to light the floor (``run``: the verb and its measurements;
``report``: its Markdown tables; ``figures``: its plots; ``anyfill``: the rows at fills no capture saw; ``jobs``: the render jobs' child processes)."""
