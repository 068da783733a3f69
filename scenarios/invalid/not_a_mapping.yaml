# Invalid on purpose: the top level is a list.
- formations
- bounds
