"""What every model card (models/<name>/README.md) ends with, and how it is written."""
import os


def finish_card(folder, lines, commit, deviations):
    """Writes folder/README.md: `lines`, then the loss curve, the training commit and the
    deviations from the paper."""
    lines = lines + [
        "- Loss curve: ![loss](loss.png)",
        f"- Trained at commit `{commit}`.",
        "",
        "## Deviations from the paper",
    ] + [f"- {x}" for x in deviations] + [""]
    with open(os.path.join(folder, "README.md"), "w") as f:
        f.write("\n".join(lines))
