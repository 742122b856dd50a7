"""The batch experiments behind ``fuzzy-irl experiment <name>``: runs, tables, CSV/JSON, plots."""

#: each experiment's name on the command line → the module of this package whose ``add_parser(sub)`` adds it
EXPERIMENTS = {"maze": "maze_cli", "mountain-car": "mountain_car_cli", "soccer": "soccer_cli"}
