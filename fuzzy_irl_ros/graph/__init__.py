"""The IRL node graph from the user's side: ``fuzzy-irl demo`` (the whole graph as processes on a private
loopback domain, its plots) and ``fuzzy-irl run`` (the irl/run action client)."""
