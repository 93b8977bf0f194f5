"""The algorithms: sac, td3 and sac_v written once for K >= 1 seeds (``base.py`` states the
interface the off-policy loop drives), any TorchRL loss through ``torchrl_loss.py``, and
OpenAI-ES (``es.py``, its own loop)."""


class SeedView:
    """Seed k of an algorithm as one run sees it (a loop's lane, ``sacrl.evaluate``,
    ``init_from``): its acting policy and its state in a lone run's format. Updates go
    through the algorithm, for every seed at once."""

    def __init__(self, algo, k: int = 0):
        self.algo, self.k = algo, k
        self.policy = algo.policy(k)

    def state_dict(self) -> dict:
        return self.algo.seed_state(self.k)

    def load_state_dict(self, state: dict) -> None:
        self.algo.load_seed_state(self.k, state)
