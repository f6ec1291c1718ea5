"""Deep Q Learning for arena: the paper's Models 1-3 (training needs torch; features do not)."""

MODELS = ("model1", "model2", "model3")
REWARDS = ("r1", "r2", "r2-printed", "sparse")
DEFAULT_REWARD = {"model1": "r2", "model2": "r2", "model3": "sparse"}
N_ACTIONS = {"model1": 5, "model2": 25, "model3": 5}
OBS_LAYOUT = (
    "x, y of: this robot (model 2: robot 1), its ally (model 2: robot 2), enemy 1, enemy 2; "
    "x / (W - 1), y / (H - 1)"
)
