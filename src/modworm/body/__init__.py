"""The body system (MODEL.md §5): provisional, being written."""
