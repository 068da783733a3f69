# Invalid on purpose: not UTF-8 (Latin-1 e acute).
name: café
bounds: {}
