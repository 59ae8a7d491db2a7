#!/usr/bin/python3
"""Writes a policy (safetensors + JSON manifest) with random weights and test vectors computed
by an independent NumPy implementation of the actor (post-norm Transformer encoder, LibTorch
semantics). Used by the tests to check the Eigen engine and the loader; not a trained policy.

    make_policy.py OUT_DIR NAME [--seed S] [--agents A] [--uavs K] [--codebook] [--layout v1|v2]

--codebook: a coupled policy (the ISAC/MASAC baselines): 25 movements x the 6 precoding
codebook entries of core's hetuav/codebook.hpp = 150 actions, index movement * 6 + entry.
--layout v2: actors reading hetuav-tokens-v2 (15 features per token) instead of v1's 8.
"""
import argparse, hashlib, json, os, struct
import numpy as np

F, D, H, L, FF, MLP, A = 8, 64, 4, 3, 256, [256, 256, 128], 25
CODEBOOK = ["mrt/0.0", "mrt/0.3", "mrt/0.6", "zf/0.0", "zf/0.3", "zf/0.6"]


def specs():
    s = [("embed.weight", (D, F)), ("embed.bias", (D,))]
    for i in range(L):
        p = f"encoder.layers.{i}."
        s += [(p + "self_attn.in_proj_weight", (3 * D, D)), (p + "self_attn.in_proj_bias", (3 * D,)),
              (p + "self_attn.out_proj.weight", (D, D)), (p + "self_attn.out_proj.bias", (D,)),
              (p + "linear1.weight", (FF, D)), (p + "linear1.bias", (FF,)),
              (p + "linear2.weight", (D, FF)), (p + "linear2.bias", (D,)),
              (p + "norm1.weight", (D,)), (p + "norm1.bias", (D,)),
              (p + "norm2.weight", (D,)), (p + "norm2.bias", (D,))]
    fan = D
    for j, m in enumerate(MLP):
        s += [(f"mlp.{2*j}.weight", (m, fan)), (f"mlp.{2*j}.bias", (m,))]
        fan = m
    s += [("head.weight", (A, fan)), ("head.bias", (A,))]
    return s


def random_weights(rng):
    w = {}
    for name, shape in specs():
        fan_in = shape[1] if len(shape) == 2 else shape[0]
        if name.endswith("norm1.weight") or name.endswith("norm2.weight"):
            w[name] = (1.0 + 0.1 * rng.standard_normal(shape)).astype(np.float32)
        else:
            w[name] = (rng.standard_normal(shape) / np.sqrt(fan_in)).astype(np.float32)
    return w


def layer_norm(x, g, b):
    m = x.mean(axis=-1, keepdims=True)
    v = ((x - m) ** 2).mean(axis=-1, keepdims=True)
    return (x - m) / np.sqrt(v + 1e-5) * g + b


def forward(w, tokens):
    x = tokens.astype(np.float64) @ w["embed.weight"].T.astype(np.float64) + w["embed.bias"]
    hd = D // H
    for i in range(L):
        p = f"encoder.layers.{i}."
        W, b = w[p + "self_attn.in_proj_weight"].astype(np.float64), w[p + "self_attn.in_proj_bias"]
        q, k, v = x @ W[:D].T + b[:D], x @ W[D:2*D].T + b[D:2*D], x @ W[2*D:].T + b[2*D:]
        heads = []
        for h in range(H):
            s = q[:, h*hd:(h+1)*hd] @ k[:, h*hd:(h+1)*hd].T / np.sqrt(hd)
            s = np.exp(s - s.max(axis=1, keepdims=True))
            s /= s.sum(axis=1, keepdims=True)
            heads.append(s @ v[:, h*hd:(h+1)*hd])
        o = np.concatenate(heads, axis=1) @ w[p + "self_attn.out_proj.weight"].T + w[p + "self_attn.out_proj.bias"]
        x = layer_norm(x + o, w[p + "norm1.weight"], w[p + "norm1.bias"])
        f = np.maximum(x @ w[p + "linear1.weight"].T + w[p + "linear1.bias"], 0)
        f = f @ w[p + "linear2.weight"].T + w[p + "linear2.bias"]
        x = layer_norm(x + f, w[p + "norm2.weight"], w[p + "norm2.bias"])
    h = x[0]
    for j in range(len(MLP)):
        h = np.maximum(w[f"mlp.{2*j}.weight"] @ h + w[f"mlp.{2*j}.bias"], 0)
    return w["head.weight"] @ h + w["head.bias"]


def random_tokens(rng, n):
    t = np.zeros((n, F), dtype=np.float32)
    t[0, 0] = 1
    for r in range(1, n):
        t[r, 1 + rng.integers(0, 3)] = 1
    t[:, 4:6] = rng.uniform(-1, 1, (n, 2))
    t[:, 6] = rng.uniform(0, 0.3, n)
    t[:, 7] = rng.uniform(0, 1, n)
    if F > 8:  # v2: offsets in coverage radii, velocities, claim and coverage flags
        t[:, 8:10] = rng.uniform(-8, 8, (n, 2))
        t[:, 10:12] = rng.uniform(-1, 1, (n, 2))
        t[:, 12:15] = rng.integers(0, 2, (n, 3))
    return t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("name")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--agents", type=int, default=4)
    ap.add_argument("--uavs", type=int, default=4)
    ap.add_argument("--vectors", type=int, default=3)
    ap.add_argument("--codebook", action="store_true")
    ap.add_argument("--layout", choices=["v1", "v2"], default="v1")
    a = ap.parse_args()
    global A, F
    F = 15 if a.layout == "v2" else 8
    if a.codebook:
        A = 25 * len(CODEBOOK)
    rng = np.random.default_rng(a.seed)
    tensors, vectors = {}, []
    for ag in range(a.agents):
        w = random_weights(rng)
        for name, arr in w.items():
            tensors[f"agents.{ag}.{name}"] = arr
        for _ in range(a.vectors):
            n = int(rng.integers(1, 30))
            tok = random_tokens(rng, n)
            vectors.append({"agent": ag, "tokens": tok.astype(float).tolist(),
                            "logits": forward(w, tok).astype(float).tolist()})
    header, offset, blobs = {}, 0, []
    for name in sorted(tensors):
        arr = np.ascontiguousarray(tensors[name], dtype="<f4")
        header[name] = {"dtype": "F32", "shape": list(arr.shape), "data_offsets": [offset, offset + arr.nbytes]}
        offset += arr.nbytes
        blobs.append(arr.tobytes())
    header["__metadata__"] = {"format": "hetuav-policy"}
    hjson = json.dumps(header, separators=(",", ":")).encode()
    hjson += b" " * ((8 - len(hjson) % 8) % 8)
    body = struct.pack("<Q", len(hjson)) + hjson + b"".join(blobs)
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, a.name + ".safetensors"), "wb") as f:
        f.write(body)
    manifest = {
        "name": a.name, "version": "0.0.1-test", "sha256": hashlib.sha256(body).hexdigest(),
        "architecture": {"features": F, "d_model": D, "heads": H, "layers": L, "feedforward": FF,
                         "mlp": MLP, "actions": A, "norm": "post", "layer_norm_eps": 1e-5, "activation": "relu"},
        "action_encoding": {"speed_levels_mps": [0, 4, 4 * (25/4) ** (1/3), 4 * (25/4) ** (2/3), 25],
                            "directions": ["+y", "-y", "-x", "+x", "still"],
                            "index": "speed_level * 5 + direction"},
        "observation": {"features": F, "layout": "hetuav-tokens-" + a.layout},
        "agents": a.agents, "uav_agent": [k % a.agents for k in range(a.uavs)],
        "scenario": "paper-4uav", "recipe": {"kind": "random-weights-test", "seed": a.seed},
        "test_vectors": vectors,
    }
    if a.codebook:
        manifest["action_encoding"]["precoding_codebook"] = CODEBOOK
        manifest["action_encoding"]["index"] = "(speed_level * 5 + direction) * 6 + codebook_entry"
    with open(os.path.join(a.out, a.name + ".json"), "w") as f:
        json.dump(manifest, f)


if __name__ == "__main__":
    main()
