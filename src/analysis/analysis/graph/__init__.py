"""Graph access: the flight client that flies flights, the launcher with reserved domains."""
