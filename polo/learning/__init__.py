"""POLoNet: a U-Net that predicts the two POLo sums from the map crop.

Modules (imported lazily; only ``data``/``system``/``training`` need Lightning):

* ``unet`` - :class:`PoloUNet`, the network (``skip_connections`` for the ablation).
* ``features`` - ScoringGrid -> POLoNet input, candidate (navigable) cells, path-cost proxy.
* ``augment`` - dihedral transforms + translation applied to input, label and mask together.
* ``shards`` - the on-disk pair format written by ``runner=datagen``.
* ``datagen`` - exact labels of a map crop, the episode hook that collects pairs, the shard
  store of ``runner=datagen``.
* ``data`` - :class:`PoloNetDataModule` (memory-mapped shard caches, label normalisation).
* ``system`` - :class:`PoloNetSystem`, the LightningModule (masked L1).
* ``training`` - the pieces of ``runner=train`` around Lightning's Trainer (logger, export).
* ``decisions`` / ``evaluation`` - decision regret and the test-set evaluation of
  ``runner=eval_polonet``.
* ``checkpoint`` - the plain ``polonet-v1`` checkpoint the scorer loads.
* ``scorer`` - :class:`PoloNetScorer` (``scorer=polonet``).
"""
