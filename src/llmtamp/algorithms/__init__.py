"""INCREMENTAL, FOCUSED, ADAPTIVE and BILEVEL over the optimistic stream machinery."""
