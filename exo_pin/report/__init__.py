"""At the edge: printed tables, file writers and figures."""
