"""Recording and bag I/O: recorder, replay, reindex, MCAP reader and writer, flight record."""
