"""The credits a model trained on a corpus must carry, by the corpus's data sources: written
into the model file's provenance (`data_credits`) by the exporter, shown by the add-on's Model
sub-panel, listed in the model card and in the add-on zip's CREDITS.txt.

AIST++ is CC BY 4.0: the terms allow any use, commercial included, with attribution and a
note of the changes made; the CMU database asks for its acknowledgement line."""

AIST = (
    "AIST++ (Li, Yang, Ross, Kanazawa, 'AI Choreographer', ICCV 2021), SMPL fits of the AIST "
    "Dance Video Database (Tsuchida et al., ISMIR 2019). AIST++ annotations (c) Google LLC, "
    "CC BY 4.0 (https://creativecommons.org/licenses/by/4.0/). Changes: every second frame "
    "of the 60 fps fits, translation in metres, Z up, tokenized into this model's bins."
)
CMU = (
    "The data used in this project was obtained from mocap.cs.cmu.edu. The database was "
    "created with funding from NSF EIA-0196217."
)

# Source value of the corpus (its folder name, or the reader's name) -> the credit.
CREDITS_BY_SOURCE = {"aistpp": AIST, "aist": AIST, "cmu": CMU, "cmu_general": CMU}


def credits_for(sources) -> list[str]:
    """The distinct credits of these source values, in a fixed order (unknown sources, e.g.
    AMASS sub-datasets, carry none here: their licences are the user's to honour)."""
    out = []
    for source in sorted(sources):
        text = CREDITS_BY_SOURCE.get(source)
        if text and text not in out:
            out.append(text)
    return out
