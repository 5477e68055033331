"""Live users: the same server in real time, answered by people from a browser (``repro serve``).

- :mod:`realtime`: SimPy's real-time environment, taking calls from other threads between its
  events, each at a virtual instant of its own.
- :mod:`answers`: who answers for each user, a person's client process, the record of her
  answers (``answers.parquet``) and the replay that feeds them back (no web, no real time).
- :mod:`desk`: the thread-safe meeting point of the run and the pages: each person's pair, her
  answers checked (stale, duplicate and malformed ones refused), the run's end.
- :mod:`web`: the pages, a small tornado app on 127.0.0.1 (``static/``: the page itself).
- :mod:`session`: one live run, from its start to its written directory.
"""
