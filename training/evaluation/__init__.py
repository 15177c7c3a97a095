"""Evaluation suites: the validation paths used for selection and tuning (``validation``) and
the held-out suite of the benchmark (``heldout``), disjoint from every training seed."""
