"""maglev-drake: vertical dynamics of an EDS maglev vehicle over null-flux coils, on Drake."""

__version__ = "0.1.0"
