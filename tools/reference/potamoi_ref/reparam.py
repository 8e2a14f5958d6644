"""reparameterize(model) -> InferencePotamoi (every branch, BN and layer scale folded)."""

import torch


def reparameterize(model):
    """Returns the inference form of a training-form Potamoi, in eval mode. `model` is not
    modified; BN running statistics are used, so call it on a trained (or randomised) model."""
    was_training = model.training
    model.eval()
    with torch.no_grad():
        m = model.to_inference()
    model.train(was_training)
    return m.eval()
