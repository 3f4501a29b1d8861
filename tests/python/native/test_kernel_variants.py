"""Every compiled kernel variant (kernels.h: avx512, avx2, base; DANCELM_KERNELS picks a
lesser one) gives the PyTorch reference's logits to 1e-4, for a full prefill and for a
prefill followed by single steps, and the steps give exactly the prefill's logits."""

import os
import subprocess
import sys

import numpy as np
import pytest
import torch
from model_testing import write_spread_model

import dancelm_native as dn

WORKER = r"""
import sys
import numpy as np
import dancelm_native as dn
model_path, ids_path, out_path = sys.argv[1:4]
ids = np.load(ids_path)
m = dn.Model.load(model_path)
full = m.decoder(ids.shape[0]).feed(ids)
dec = m.decoder(ids.shape[0])
steps = [dec.feed(ids[:, :20])] + [dec.feed(ids[:, i:i + 1]) for i in range(20, ids.shape[1])]
np.savez(out_path, full=full, steps=np.concatenate(steps, 1), variant=dn.kernel_instruction_set())
"""


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("variants")
    path = folder / "demo.safetensors"
    ref = write_spread_model(path, "demo", 3)
    ids = torch.randint(
        0, ref.config.vocab_size, (2, 70), generator=torch.Generator().manual_seed(7)
    )
    with torch.no_grad():
        expected = ref(ids).numpy()
    ids_path = folder / "ids.npy"
    np.save(ids_path, ids.numpy().astype(np.int32))
    return folder, path, ids_path, expected


@pytest.mark.parametrize("variant", ["avx512", "avx2", "base"])
def test_variant_matches_pytorch(reference, variant):
    folder, path, ids_path, expected = reference
    out = folder / f"{variant}.npz"
    env = dict(
        os.environ,
        DANCELM_KERNELS=variant,
        PYTHONPATH=os.pathsep.join([os.path.dirname(dn.__file__)] + sys.path),
    )
    p = subprocess.run(
        [sys.executable, "-c", WORKER, str(path), str(ids_path), str(out)],
        capture_output=True,
        text=True,
        env=env,
    )
    assert p.returncode == 0, p.stderr
    got = np.load(out)
    if str(got["variant"]) != variant:
        pytest.skip(f"this processor has no {variant} (ran {got['variant']})")
    assert np.abs(got["full"] - expected).max() <= 1e-4
    assert np.array_equal(got["steps"], got["full"])
