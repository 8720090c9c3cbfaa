"""What the public API accepts and how it gets in: our own solids and figures, shapes straight
from CAD code (build123d, cadquery, OCP; :mod:`.cad`) and plane figures from any file
(:mod:`.figures`). The adapters dispatch; the conversion lives in :mod:`propgeo_occ.occ` and the
mathematics in the numpy core, so this package imports OCCT only when such an input comes in."""
