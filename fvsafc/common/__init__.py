"""Helpers every layer shares: the error type, atomic file writing, JSON-safe values, number
formatting. Nothing here knows about controllers or plants."""
