# The SQLite database of inventory mapping (database_path /var/lib/rackscan/inventory.db).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: inventory-db
  labels: { app.kubernetes.io/name: inventory-mapping }
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests: { storage: 1Gi }
