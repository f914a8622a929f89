"""Figures, comparison tables and text summaries of runs (read from their archives)."""
