"""POLoNet: a U-Net that predicts the two POLo sums from the map crop.

Modules (imported lazily; only ``data``/``system`` need Lightning):

* ``unet`` - :class:`PoloUNet`, the network (``skip_connections`` for the ablation).
* ``features`` - ScoringGrid -> POLoNet input, candidate (navigable) cells, path-cost proxy.
* ``augment`` - dihedral transforms + translation applied to input, label and mask together.
* ``shards`` - the on-disk pair format written by ``runner=datagen``.
* ``datagen`` - exact labels of a map crop, the episode hook that collects pairs, the shard
  store of ``runner=datagen``.
* ``data`` - :class:`PoloNetDataModule` (memory-mapped shard caches, label normalisation).
* ``system`` - :class:`PoloNetSystem`, the LightningModule (masked L1).
* ``checkpoint`` - the plain ``polonet-v1`` checkpoint the scorer loads.
* ``scorer`` - :class:`PoloNetScorer` (``scorer=polonet``).
"""
