"""One function per constraint family and per cost term (see ``compiler.table``)."""
