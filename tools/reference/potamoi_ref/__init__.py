"""PyTorch reference implementation of Potamoi (WaterVG) for training, export and parity fixtures.

Layout:
  config.py      configuration loading/validation (JSON files in tools/reference/configs/)
  layers.py      conv/BN units, MobileOne/RepVGG branches and BN-folding helpers
  fastvit.py     FastViT image encoder (training form)
  radar.py       radar encoder and ARW (training form)
  albert.py      ALBERT text encoder (shared by both forms)
  fusion.py      MHSCA and MHCA (training form)
  pan.py         lite Rep-PAN, option A (training form)
  heads.py       YOLOv8 REC heads and PP-LiteSeg RES head (training form)
  model.py       Potamoi (training form)
  infer.py       inference-form module tree; its state_dict names are the weight-file contract
  reparam.py     reparameterize(model) -> InferencePotamoi
  safetensors_io.py, checkpoint.py   weight files, checkpoint and Hugging Face ALBERT import
  tokenizer.py, preprocess.py, decode.py, flops.py
"""

MODEL_FORMAT = "potamoi-1"
