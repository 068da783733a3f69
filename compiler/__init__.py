"""Bernstein surface math and the transcription of scenarios into CasADi NLPs."""
