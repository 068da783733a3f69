"""NLP backends, solutions mapped back to named surfaces, and certificates."""
