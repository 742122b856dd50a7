"""The paper's reported numbers, printed next to ours for comparison (never used in a computation)."""

TABLE_2 = {"projection": (26.844, 3.280), "proposed": (23.299, 2.582)}  # maze, mean ± SD iterations
TABLE_3 = {"projection": (74.421, 8.203), "proposed": (63.672, 5.956)}  # mountain car
TABLE_4 = {"projection": (85.974, 9.956), "proposed": (73.722, 6.620)}  # robot soccer
TABLE_5_ROUNDS = (100, 200, 300, 400, 500)  # robot soccer, Q-learning rounds per IRL iteration
TABLE_5 = {"dissimilarity": (278.6, 195.69, 156.29, 109.91, 74.77), "fuzzy": (213.66, 153.11, 128.88, 88.19, 69.98)}


def mean_sd_line(name: str, table: dict) -> str:
    p, q = table["projection"], table["proposed"]
    return f"paper {name}: projection (counterpart) {p[0]} ± {p[1]}, proposed {q[0]} ± {q[1]}"


def table5_line() -> str:
    rounds = "/".join(map(str, TABLE_5_ROUNDS))
    return (f"paper Table 5 (rounds {rounds}, soccer): proposed {', '.join(map(str, TABLE_5['dissimilarity']))}; "
            f"proposed-fuzzy {', '.join(map(str, TABLE_5['fuzzy']))}")
