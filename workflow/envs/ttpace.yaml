# Environment for `snakemake --use-conda`; without it the rules use the active
# environment, where the README's set-up command installed ttpace.
channels:
  - conda-forge
dependencies:
  - python>=3.11
  - pip
  - pip:
      - -e ../..
