"""Fleet aggregation: many formations' ``/diagnostics`` statuses merged into one health summary,
and their alert timelines (``summary.py``)."""
