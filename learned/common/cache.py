"""The data cache the trainers share: what a build function made, saved with the settings it was
made from and rebuilt when any of them differs."""
import json
import os

import torch


def cached_build(cache, build, kw, ignore=("log",)):
    """build(**kw), cached in the file `cache` under a key of kw's settings (the names in
    `ignore` left out: they do not change the data); kw["log"] reports a cache hit."""
    key = json.dumps({k: v for k, v in kw.items() if k not in ignore}, sort_keys=True)
    if os.path.exists(cache):
        data = torch.load(cache)
        if data.get("key") == key:
            kw["log"](f"data: {cache} (cached)")
            return data
    data = build(**kw)
    data["key"] = key
    os.makedirs(os.path.dirname(cache), exist_ok=True)
    torch.save(data, cache + ".tmp")
    os.replace(cache + ".tmp", cache)
    return data
