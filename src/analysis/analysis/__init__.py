"""Recorder, replay, offline frontier analysis, figures, report and the study driver."""
