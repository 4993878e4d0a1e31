"""Figures of naogait (matplotlib, Agg backend; needs the ``sim`` extra)."""
