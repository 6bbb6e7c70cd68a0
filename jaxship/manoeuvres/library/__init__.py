"""The registered manoeuvres: one module per manoeuvre, each calling
jaxship.manoeuvres.registry.register(Manoeuvre(...)) at import. The registry
imports every module here (pkgutil) the first time it is read, so a new
manoeuvre is one new module in this folder and its tests (docs/manoeuvres.md,
"Add a manoeuvre")."""
