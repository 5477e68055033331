"""Benchmarks: ``make bench`` runs each module's ``main()`` in turn and prints its report."""
