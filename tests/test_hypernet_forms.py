"""The quadratic forms of HyPoGen's update codes: the hand-written backward used while training gives the
gradients autograd gives through the plain product, and both paths give the same values."""

import torch

from hypergoal.training.modules.hypernet import _quadratic_forms


def symmetric_forms(n_layers: int, n: int, forms: int, seed: int) -> torch.Tensor:
    """Random symmetric M_q laid out as the read-out (L, n, Q n): [v, q n + u] = M_q[v, u]."""
    g = torch.Generator().manual_seed(seed)
    m = torch.randn(n_layers, forms, n, n, generator=g, dtype=torch.float64)
    return (m + m.transpose(-1, -2)).permute(0, 2, 1, 3).reshape(n_layers, n, forms * n)


def test_forms_are_the_codes_quadratic_forms_on_both_paths():
    readout = symmetric_forms(3, 7, 5, 0)
    code = torch.randn(3, 4, 7, dtype=torch.float64)
    expected = torch.einsum("lbv,lvqu,lbu->lbq", code, readout.view(3, 7, 5, 7), code)
    with torch.no_grad():
        plain = _quadratic_forms(code, readout)
    trained = _quadratic_forms(code.requires_grad_(), readout)
    assert trained.grad_fn is not None and "QuadraticForms" in type(trained.grad_fn).__name__
    torch.testing.assert_close(plain, expected, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(trained.detach(), expected, rtol=1e-12, atol=1e-12)


def test_the_hand_written_backward_gives_autograds_gradients():
    readout = symmetric_forms(2, 9, 4, 1).requires_grad_()
    code = torch.randn(2, 6, 9, dtype=torch.float64, requires_grad=True)
    weights = torch.randn(2, 6, 4, dtype=torch.float64)
    grads = []
    for fn in (_quadratic_forms,
               lambda c, r: torch.einsum("lbv,lvqu,lbu->lbq", c, r.view(2, 9, 4, 9), c)):
        code.grad = readout.grad = None
        (fn(code, readout) * weights).sum().backward()
        grads.append((code.grad.clone(), readout.grad.clone()))
    (code_fast, readout_fast), (code_ref, readout_ref) = grads
    assert code_ref.abs().max() > 1.0  # a real gradient, not zeros
    torch.testing.assert_close(code_fast, code_ref, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(readout_fast, readout_ref, rtol=1e-12, atol=1e-12)
