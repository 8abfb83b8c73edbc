# Jupyter Book 1 configuration of the course website (built by `hrl-teach course build`).
# The notebooks arrive executed (fast mode) and as the student edition: nothing runs here.
title: "hrl_teach"
author: the hrl_teach authors
copyright: ""
only_build_toc_files: true
exclude_patterns: ["node_modules/**", "**/.ipynb_checkpoints/**", "README.md"]

execute:
  execute_notebooks: "off"

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence
    - deflist

html:
  favicon: favicon.svg
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false
  use_download_button: true
  home_page_in_navbar: true

launch_buttons:
  notebook_interface: none
  binderhub_url: ""
  jupyterhub_url: ""
  thebe: false
  colab_url: ""

sphinx:
  config:
    # MathJax is served from the site itself (copied from npm's mathjax package by the build),
    # so equations render with no network.
    # (the build puts it in _vendor/, a static folder of its own: Jupyter Book would load every .js in _static/).
    html_static_path: ["_vendor"]
    mathjax_path: mathjax/tex-chtml.js
    html_show_sourcelink: false
    html_show_copyright: false
    nb_merge_streams: true
    suppress_warnings: ["mystnb.unknown_mime_type"]
