"""Runs -> statistics, tables, figures and reports."""
