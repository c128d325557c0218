-- Drives `rmr lsp` from Neovim's own LSP client (0.7+), headless.
-- Reads its settings from the JSON file named by $RMR_NVIM_CONFIG and writes
-- what it saw to the file named by `result`; the pytest side asserts on it.
local cfg = vim.fn.json_decode(table.concat(vim.fn.readfile(os.getenv("RMR_NVIM_CONFIG")), "\n"))
local out = { steps = {} }

local function finish(err)
  if err then out.error = tostring(err) end
  vim.fn.writefile({ vim.fn.json_encode(out) }, cfg.result)
  vim.cmd("qa!")
end

local function lsp_code(d)
  if d.code then return d.code end
  return d.user_data and d.user_data.lsp and d.user_data.lsp.code
end

local ok, err = pcall(function()
  vim.cmd("edit " .. vim.fn.fnameescape(cfg.file))
  local bufnr = vim.api.nvim_get_current_buf()
  local caps = vim.lsp.protocol.make_client_capabilities()
  if cfg.general then        -- LSP 3.17, as Neovim 0.10+ and Helix offer it
    caps.general = caps.general or {}
    caps.general.positionEncodings = cfg.offer
  else                       -- the clangd extension Neovim 0.7-0.9 users configure
    caps.offsetEncoding = cfg.offer
  end
  local client_id = vim.lsp.start_client({
    name = "rmr", cmd = cfg.cmd, root_dir = cfg.root, capabilities = caps,
    -- Neovim before 0.10 reads the server's answer itself (as lspconfig does):
    on_init = function(client, result)
      if result.offsetEncoding then client.offset_encoding = result.offsetEncoding end
      local pe = result.capabilities and result.capabilities.positionEncoding
      if cfg.general and pe then client.offset_encoding = pe end
    end,
  })
  assert(client_id, "the client did not start")
  vim.lsp.buf_attach_client(bufnr, client_id)
  local client
  assert(vim.wait(20000, function()
    client = vim.lsp.get_client_by_id(client_id)
    return client ~= nil and client.initialized
  end, 50), "the server did not initialize")
  out.offset_encoding = client.offset_encoding
  local enc = client.offset_encoding

  -- 1. diagnostics: byte columns, which Neovim derives with the negotiated encoding
  assert(vim.wait(20000, function() return #vim.diagnostic.get(bufnr) > 0 end, 50), "no diagnostics")
  out.diagnostics = {}
  for _, d in ipairs(vim.diagnostic.get(bufnr)) do
    table.insert(out.diagnostics, { code = lsp_code(d), lnum = d.lnum, col = d.col,
                                    end_lnum = d.end_lnum, end_col = d.end_col })
  end

  local function params_at(row, bytecol)
    vim.api.nvim_win_set_cursor(0, { row + 1, bytecol })
    return vim.lsp.util.make_position_params(0, enc)
  end
  local function request(method, params)
    local res = vim.lsp.buf_request_sync(bufnr, method, params, 20000)
    assert(res and res[client_id], "no answer to " .. method)
    assert(not res[client_id].err, method .. ": " .. vim.inspect(res[client_id].err))
    return res[client_id].result
  end

  -- 2. delete the line with the invalid characters (an incremental didChange)
  vim.api.nvim_buf_set_lines(bufnr, cfg.bad_line, cfg.bad_line + 1, false, {})
  assert(vim.wait(20000, function()
    for _, d in ipairs(vim.diagnostic.get(bufnr)) do
      if lsp_code(d) == "E001" then return false end
    end
    return true
  end, 50), "the E001 diagnostics stayed after the edit")

  -- 3. hover and definition on `beep` in the rule after the non-ASCII comment
  local row, col = cfg.use[1], cfg.use[2]
  local hover = request("textDocument/hover", params_at(row, col))
  out.hover = hover and hover.contents and hover.contents.value
  local def = request("textDocument/definition", params_at(row, col))
  local loc = def[1] or def
  out.definition = { line = loc.range.start.line, character = loc.range.start.character,
                     uri = loc.uri }

  -- 4. rename beep -> honk, applied by Neovim with its encoding
  local p = params_at(row, col)
  p.newName = "honk"
  local edit = request("textDocument/rename", p)
  vim.lsp.util.apply_workspace_edit(edit, enc)
  out.after_rename = vim.api.nvim_buf_get_lines(bufnr, 0, -1, false)

  -- 5. the server follows the edit: hover on the new name
  assert(vim.wait(20000, function()
    local h = vim.lsp.buf_request_sync(bufnr, "textDocument/hover", params_at(row, col), 5000)
    local r = h and h[client_id] and h[client_id].result
    return r ~= nil and r.contents.value:find("honk") ~= nil
  end, 100), "hover after the rename does not know `honk`")

  -- 6. formatting, applied by Neovim
  local edits = request("textDocument/formatting", {
    textDocument = { uri = vim.uri_from_bufnr(bufnr) },
    options = { tabSize = 4, insertSpaces = true } })
  vim.lsp.util.apply_text_edits(edits or {}, bufnr, enc)
  out.formatted = vim.api.nvim_buf_get_lines(bufnr, 0, -1, false)
  vim.lsp.stop_client(client_id)
end)
finish(not ok and err or nil)
